// Numbers as users type them in options: decimal only. std::stod also reads hexadecimal
// ("0x10" = 16), infinities and leading white space, none of which an option means; and an
// error that echoes a 300-digit argument back is not readable.
#pragma once

#include <charconv>
#include <cmath>
#include <string>
#include <string_view>
#include <system_error>

#include "ecompass/expected.hpp"

namespace ecompass {

// `text` for a message: at most `max_chars` of it, "..." marking a cut.
inline std::string excerpt(std::string_view text, std::size_t max_chars = 40) {
  if (text.size() <= max_chars) return std::string(text);
  return std::string(text.substr(0, max_chars)) + "...";
}

// A finite decimal number written whole in `text` ("12", "-0.5", "+3e-4"), or
// "'TEXT' is not a decimal number".
inline Expected<double> parse_decimal(std::string_view text) {
  std::string_view digits = text;
  if (!digits.empty() && digits.front() == '+') digits.remove_prefix(1);
  double value = 0.0;
  const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), value,
                                         std::chars_format::general);
  if (digits.empty() || ec != std::errc() || end != digits.data() + digits.size() ||
      !std::isfinite(value))
    return Unexpected("'" + excerpt(text) + "' is not a decimal number");
  return value;
}

}  // namespace ecompass
