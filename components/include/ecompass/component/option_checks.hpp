// Range checks for numeric command-line and config options. CLI11's own CLI::Range lets NaN
// through (every comparison with NaN is false) and accepts "inf", so an option such as
// `--pitch-deg nan` or `--duration 1e308` reached the code as a value it cannot handle.
#pragma once

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "ecompass/decimal_number.hpp"

namespace ecompass::component {

// A finite number within [lo, hi]; the error names the range (CLI11 prefixes the option).
inline CLI::Validator finite_in(double lo, double hi, const std::string& unit = "") {
  std::ostringstream desc;
  desc << "[" << lo << ", " << hi << "]" << (unit.empty() ? "" : " " + unit);
  const std::string range = desc.str();
  return CLI::Validator(
      [lo, hi, range](std::string& text) -> std::string {
        // parse_decimal refuses "nan", "inf" and hexadecimal: say so plainly either way.
        const auto v = parse_decimal(text);
        if (!v) return "'" + excerpt(text) + "' is not a finite number in " + range;
        if (*v < lo || *v > hi) return "'" + excerpt(text) + "' is outside " + range;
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
          return "'" + excerpt(text) + "' is not a whole number in " + range;
        }
        if (used != text.size()) return "'" + excerpt(text) + "' is not a whole number in " + range;
        if (v < lo || v > hi) return "'" + excerpt(text) + "' is outside " + range;
        return {};
      },
      range);
}

// A text of lo..hi characters, all of them letters, digits or one of `extra` when `extra` is
// given (an id that names a folder or fits a bounded IDL string).
inline CLI::Validator text_of(std::size_t lo, std::size_t hi, const std::string& extra = "") {
  const std::string what = std::to_string(lo) + " to " + std::to_string(hi) + " characters" +
                           (extra.empty() ? "" : ", letters, digits or '" + extra + "'");
  return CLI::Validator(
      [lo, hi, extra, what](std::string& text) -> std::string {
        const bool plain =
            extra.empty() || std::all_of(text.begin(), text.end(), [&](unsigned char c) {
              return std::isalnum(c) != 0 || extra.find(static_cast<char>(c)) != std::string::npos;
            });
        if (text.size() < lo || text.size() > hi || !plain)
          return "expected " + what + ", got '" + excerpt(text) + "'";
        return {};
      },
      what);
}

// A position option: LAT LON [HEIGHT_M] as separate words or joined by commas ("52.5,13.4,34"),
// min_values to 3 finite numbers within +-1e6 (the command checks the ranges of latitude and
// longitude). CLI11's own ->delimiter(',') drops an empty item, so "52.5,,13.4" (a longitude
// left out) became latitude 52.5, longitude 13.4; here it is refused.
inline CLI::Option* add_position_option(CLI::App& app, const std::string& name,
                                        std::vector<double>& out, const std::string& help,
                                        std::size_t min_values) {
  std::ostringstream shown;  // the default as --print-config shows a list: "[a,b,c]"
  for (std::size_t i = 0; i < out.size(); ++i) shown << (i == 0 ? "[" : ",") << out[i];
  if (!out.empty()) shown << "]";
  const std::string form = min_values == 3 ? "LAT LON HEIGHT_M" : "LAT LON [HEIGHT_M]";
  const std::string counted = min_values == 3 ? "3 values" : "2 or 3 values";
  auto* opt = app.add_option(
      name,
      [&out, name, min_values, form, counted](const CLI::results_t& words) {
        std::vector<double> values;
        for (const std::string& word : words) {
          for (std::size_t start = 0;;) {
            const std::size_t comma = word.find(',', start);
            const std::string item =
                word.substr(start, comma == std::string::npos ? comma : comma - start);
            if (item.empty())
              throw CLI::ValidationError(
                  name, "an empty item in '" + excerpt(word) + "': " + form + ", each a number");
            const auto v = parse_decimal(item);
            if (!v || std::abs(*v) > 1e6)
              throw CLI::ValidationError(
                  name, "'" + excerpt(item) + "' is not a finite number in [-1e+06, 1e+06]");
            values.push_back(*v);
            if (comma == std::string::npos) break;
            start = comma + 1;
          }
        }
        if (values.size() < min_values || values.size() > 3)
          throw CLI::ValidationError(
              name, form + " is " + counted + ", got " + std::to_string(values.size()));
        out = values;
        return true;
      },
      help);
  opt->expected(1, 3)->type_name(form);
  if (!out.empty()) opt->default_str(shown.str());
  return opt;
}

// A position option's values one number per item, as --print-config writes them: the words
// given ("52.5,13.4" "34") split at their commas.
inline bool is_position_option(const CLI::Option& opt) {
  return opt.get_type_name().rfind("LAT LON", 0) == 0;
}
inline std::vector<std::string> position_items(const std::vector<std::string>& words) {
  std::vector<std::string> items;
  for (const std::string& word : words) {
    std::stringstream in(word);
    for (std::string item; std::getline(in, item, ',');) items.push_back(item);
  }
  return items;
}

// The longest option value taken (PATH_MAX): anything longer is a mistake, and refusing it keeps
// every message that quotes an option readable.
inline constexpr std::size_t kMaxOptionValueBytes = 4096;

// A whole-number option's text: CLI11 reads "010" as octal 8, "0x10" as 16, and an unsigned
// option's "-1" as 2^64 - 1 (so `--samples -1` meant no bound). Digits only, with a '-' only
// where the type is signed, no leading zero (ambiguous: octal to CLI11), within 64 bits (CLI11
// refuses what overflows a narrower type).
inline std::string check_whole_number(const std::string& text, bool is_signed) {
  const bool negative = !text.empty() && text.front() == '-';
  const std::string digits = text.substr(negative ? 1 : 0);
  if (digits.empty() || digits.find_first_not_of("0123456789") != std::string::npos)
    return "'" + excerpt(text) + "' is not a whole decimal number";
  if (negative && !is_signed) return "'" + excerpt(text) + "' is negative; this is a count or id";
  if (digits.size() > 1 && digits.front() == '0')
    return "'" + excerpt(text) + "' has a leading zero (read as octal); write it without";
  errno = 0;
  const unsigned long long magnitude = std::strtoull(digits.c_str(), nullptr, 10);
  const unsigned long long limit =
      is_signed ? 9223372036854775807ULL + (negative ? 1 : 0) : 18446744073709551615ULL;
  if (errno == ERANGE || magnitude > limit)
    return "'" + excerpt(text) + "' does not fit in 64 bits";
  return {};
}

// A whole number in [0, 2^64 - 1], decimal digits only: CLI11 reads an unsigned option with
// strtoull, which turns "-1" into 18446744073709551615 and clamps "18446744073709551616" to it.
// (check_every_option checks every unsigned option so too; this one names the range in --help.)
inline CLI::Validator unsigned_64() {
  return CLI::Validator(
      [](std::string& text) -> std::string { return check_whole_number(text, false); },
      "[0, 18446744073709551615]");
}

// What every option value of every command must be: not empty (an empty value used to mean "not
// given", so `sim --start-time ''` ran at 1970), at most kMaxOptionValueBytes, and for a FLOAT
// option a decimal number (CLI11 reads "0x10" as 16 and "" as 0), for a whole-number one what
// check_whole_number accepts.
inline void check_every_option(CLI::App& app) {
  for (CLI::Option* opt : app.get_options()) {
    if (opt->get_type_size() == 0) continue;  // a flag
    const std::string type = opt->get_type_name();
    const bool decimal = type.find("FLOAT") != std::string::npos;
    const bool whole = type.rfind("INT", 0) == 0 || type.rfind("UINT", 0) == 0;
    const bool is_signed = type.rfind("INT", 0) == 0;
    opt->check(CLI::Validator(
        [decimal, whole, is_signed](std::string& text) -> std::string {
          if (text.empty()) return "an empty value";
          if (text.size() > kMaxOptionValueBytes)
            return "a value of " + std::to_string(text.size()) + " bytes (at most " +
                   std::to_string(kMaxOptionValueBytes) + ")";
          if (decimal) {
            const auto v = parse_decimal(text);
            if (!v) return v.error();
          }
          if (whole) return check_whole_number(text, is_signed);
          return {};
        },
        "", "value check"));
  }
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; }))
    check_every_option(*sub);
}

}  // namespace ecompass::component
