// JSON text with the position of a syntax error and a bounded nesting depth (internal to
// ecompass_calibration_io).
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "ecompass/expected.hpp"

namespace ecompass::calibration {

// Parses `text` as JSON. The error is "not valid JSON: parse error at line L, column C: ..." (or
// names the nesting depth, which is limited to `max_depth` so that hostile input cannot exhaust
// the stack).
Expected<nlohmann::json> parse_json_text(const std::string& text, int max_depth = 32);

}  // namespace ecompass::calibration
