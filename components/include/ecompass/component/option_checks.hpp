// Range checks for numeric command-line and config options. CLI11's own CLI::Range lets NaN
// through (every comparison with NaN is false) and accepts "inf", so an option such as
// `--pitch-deg nan` or `--duration 1e308` reached the code as a value it cannot handle.
#pragma once

#include <CLI/CLI.hpp>
#include <cerrno>
#include <cmath>
#include <cstdlib>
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

// A whole number in [0, 2^64 - 1], digits only: CLI11 reads an unsigned option with strtoull,
// which turns "-1" into 18446744073709551615 and clamps "18446744073709551616" to it.
inline CLI::Validator unsigned_64() {
  const std::string range = "[0, 18446744073709551615]";
  return CLI::Validator(
      [range](std::string& text) -> std::string {
        const bool digits =
            !text.empty() && text.find_first_not_of("0123456789") == std::string::npos;
        if (!digits) return "'" + text + "' is not a whole number in " + range;
        errno = 0;
        (void)std::strtoull(text.c_str(), nullptr, 10);
        if (errno == ERANGE) return "'" + text + "' is outside " + range;
        return {};
      },
      range);
}

}  // namespace ecompass::component
