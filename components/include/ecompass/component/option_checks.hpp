// Range checks for numeric command-line and config options. CLI11's own CLI::Range lets NaN
// through (every comparison with NaN is false) and accepts "inf", so an option such as
// `--pitch-deg nan` or `--duration 1e308` reached the code as a value it cannot handle.
#pragma once

#include <CLI/CLI.hpp>
#include <cmath>
#include <sstream>
#include <string>

namespace ecompass::component {

// A finite number within [lo, hi]; the error names the range (CLI11 prefixes the option).
inline CLI::Validator finite_in(double lo, double hi, const std::string& unit = "") {
  std::ostringstream desc;
  desc << "[" << lo << ", " << hi << "]" << (unit.empty() ? "" : " " + unit);
  const std::string range = desc.str();
  return CLI::Validator(
      [lo, hi, range](std::string& text) -> std::string {
        double v = 0;
        std::istringstream in(text);
        in >> v;
        if (in.fail() || !in.eof()) {
          // istringstream refuses "nan"/"inf" text; say so plainly either way.
          return "'" + text + "' is not a finite number in " + range;
        }
        if (!std::isfinite(v) || v < lo || v > hi) return "'" + text + "' is outside " + range;
        return {};
      },
      range);
}

// A whole number within [lo, hi] (for options bound to integers wider than their range).
inline CLI::Validator integer_in(long long lo, long long hi) {
  const std::string range = "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  return CLI::Validator(
      [lo, hi, range](std::string& text) -> std::string {
        std::size_t used = 0;
        long long v = 0;
        try {
          v = std::stoll(text, &used, 10);
        } catch (const std::exception&) {
          return "'" + text + "' is not a whole number in " + range;
        }
        if (used != text.size()) return "'" + text + "' is not a whole number in " + range;
        if (v < lo || v > hi) return "'" + text + "' is outside " + range;
        return {};
      },
      range);
}

}  // namespace ecompass::component
