#include "json_text.hpp"

#include <algorithm>
#include <set>
#include <vector>

#include "ecompass/decimal_number.hpp"

namespace ecompass::calibration {

namespace {

// Deepest nesting of arrays and objects in `text` (brackets inside strings do not count).
int nesting_depth(const std::string& text) {
  int depth = 0, deepest = 0;
  bool in_string = false, escaped = false;
  for (const char c : text) {
    if (in_string) {
      if (escaped) {
        escaped = false;
      } else if (c == '\\') {
        escaped = true;
      } else if (c == '"') {
        in_string = false;
      }
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      deepest = std::max(deepest, ++depth);
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return deepest;
}

}  // namespace

Expected<nlohmann::json> parse_json_text(const std::string& text, int max_depth) {
  if (const int depth = nesting_depth(text); depth > max_depth) {
    return Unexpected("not valid here: arrays and objects nested " + std::to_string(depth) +
                      " deep (at most " + std::to_string(max_depth) + ")");
  }
  // nlohmann::json keeps the last of two equal keys in an object, so the first would be ignored
  // without a word (a hand-edited file with "field_uT" twice): the parse watches the keys of each
  // open object and the first key given twice refuses the file.
  std::vector<std::set<std::string>> open_objects;
  std::string duplicate;
  const auto watch_keys = [&](int, nlohmann::json::parse_event_t event, nlohmann::json& parsed) {
    using Event = nlohmann::json::parse_event_t;
    if (event == Event::object_start) open_objects.emplace_back();
    if (event == Event::object_end) open_objects.pop_back();
    if (event == Event::key && duplicate.empty() &&
        !open_objects.back().insert(parsed.get<std::string>()).second)
      duplicate = parsed.get<std::string>();
    return true;
  };
  try {
    auto parsed = nlohmann::json::parse(text, watch_keys);
    if (!duplicate.empty())
      return Unexpected("not valid here: key \"" + duplicate.substr(0, 40) +
                        "\" given twice in one object");
    return parsed;
  } catch (const nlohmann::json::exception& e) {
    // what() is "[json.exception.parse_error.101] parse error at line L, column C: ..." (or
    // "[json.exception.out_of_range.406] number overflow parsing '1e999'"), which quotes the
    // offending text whole: cut, so that a 3000-digit number does not become the message.
    const std::string what = e.what();
    const auto at = what.find("] ");
    return Unexpected("not valid JSON: " +
                      excerpt(at == std::string::npos ? what : what.substr(at + 2), 160));
  }
}

}  // namespace ecompass::calibration
