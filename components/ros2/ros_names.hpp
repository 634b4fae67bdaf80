// Which ROS 2 topics and tf2 frame a sensor module's messages go to. DDS-free, unit tested.
// A process publishes its primary module (its --sensor-id, default imu0: the reader's first
// module) on rt/ecompass/<topic> with frame_id as configured; every other module it serves on
// rt/ecompass/<token>/<topic> with frame_id <token>/<frame_id>, where <token> is the sensor_id
// spelled as a ROS name token (ROS 2 topic names allow letters, digits and single underscores,
// not starting with a digit: "imu0-2" -> "imu0_2", "2nd" -> "sensor_2nd").
#pragma once

#include <optional>
#include <string>

namespace ecompass::ros2 {

inline constexpr const char* kTopicNamespace = "rt/ecompass";  // ROS 2 name /ecompass
inline constexpr std::size_t kMaxFrameIdBytes = 128;

struct SensorRosNames {
  std::string topic_prefix;  // "rt/ecompass" or "rt/ecompass/<token>"
  std::string frame_id;
};

// The ROS name token for a sensor_id; nullopt for an id with no letter or digit.
std::optional<std::string> ros_name_token(const std::string& sensor_id);

// Empty when `frame_id` is usable as a tf2 frame name (1..kMaxFrameIdBytes bytes of letters,
// digits, '_' and '/', not starting with '/'); else what is wrong with it.
std::string frame_id_problem(const std::string& frame_id);

// The names for `sensor_id` (see above); nullopt when the id has no token.
std::optional<SensorRosNames> sensor_ros_names(const std::string& sensor_id,
                                               const std::string& primary_sensor_id,
                                               const std::string& frame_id);

}  // namespace ecompass::ros2
