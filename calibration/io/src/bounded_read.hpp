// Reading a calibration file or state without trusting its size, and JSON text with the
// position of a syntax error (internal to ecompass_calibration_io).
#pragma once

#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>

namespace ecompass::cli {

// Reads at most `max_bytes` of `path`. A longer file (or an endless device such as /dev/zero)
// is an error naming the limit, so memory stays bounded. The error names the path.
bool read_file_bounded(const std::string& path, std::size_t max_bytes, std::string& content,
                       std::string& error);

// Parses `text` as JSON. On failure returns a discarded value and sets `error` to
// "not valid JSON: parse error at line L, column C: ..." (or names the nesting depth, which is
// limited to `max_depth` so that hostile input cannot exhaust the stack).
nlohmann::json parse_json_text(const std::string& text, std::string& error, int max_depth = 32);

}  // namespace ecompass::cli
