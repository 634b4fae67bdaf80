#include "ros_names.hpp"

#include <cctype>

namespace ecompass::ros2 {

namespace {
bool is_name_char(char c) {
  return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_';
}
}  // namespace

std::optional<std::string> ros_name_token(const std::string& sensor_id) {
  std::string token;
  bool any_alnum = false;
  for (char c : sensor_id) {
    const char out = is_name_char(c) ? c : '_';
    any_alnum = any_alnum || out != '_';
    if (out == '_' && !token.empty() && token.back() == '_') continue;  // "__" is reserved
    token += out;
  }
  if (!any_alnum) return std::nullopt;
  while (token.back() == '_') token.pop_back();
  if (token.front() == '_') token.erase(0, 1);
  if (std::isdigit(static_cast<unsigned char>(token.front())) != 0) token = "sensor_" + token;
  return token;
}

std::string frame_id_problem(const std::string& frame_id) {
  if (frame_id.empty()) return "is empty";
  if (frame_id.size() > kMaxFrameIdBytes)
    return "is " + std::to_string(frame_id.size()) + " bytes, at most " +
           std::to_string(kMaxFrameIdBytes);
  if (frame_id.front() == '/') return "starts with '/' (tf2 frame names do not)";
  for (char c : frame_id) {
    if (!is_name_char(c) && c != '/')
      return std::string("has '") + c + "': use letters, digits, '_' and '/'";
  }
  return "";
}

std::optional<SensorRosNames> sensor_ros_names(const std::string& sensor_id,
                                               const std::string& primary_sensor_id,
                                               const std::string& frame_id) {
  if (sensor_id == primary_sensor_id) return SensorRosNames{kTopicNamespace, frame_id};
  const auto token = ros_name_token(sensor_id);
  if (!token) return std::nullopt;
  return SensorRosNames{std::string(kTopicNamespace) + "/" + *token, *token + "/" + frame_id};
}

}  // namespace ecompass::ros2
