#include "json_text.hpp"

#include <algorithm>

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
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    // what() is "[json.exception.parse_error.101] parse error at line L, column C: ..." (or
    // "[json.exception.out_of_range.406] number overflow parsing '1e999'").
    const std::string what = e.what();
    const auto at = what.find("] ");
    return Unexpected("not valid JSON: " + (at == std::string::npos ? what : what.substr(at + 2)));
  }
}

}  // namespace ecompass::calibration
