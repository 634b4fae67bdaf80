#include "time_text.hpp"

#include <cstdio>

namespace ecompass::cli {

std::optional<std::int64_t> parse_seconds_ns(std::string_view text) {
  // Decimal digits and a power of ten, then integer arithmetic: value = digits * 10^(exp10).
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  std::string digits;
  int exp10 = 0;
  bool seen_dot = false, seen_digit = false;
  std::size_t i = 0;
  for (; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '.' && !seen_dot) {
      seen_dot = true;
    } else if (c >= '0' && c <= '9') {
      seen_digit = true;
      if (!(digits.empty() && c == '0')) digits += c;
      if (seen_dot) --exp10;
    } else {
      break;
    }
  }
  if (!seen_digit) return std::nullopt;
  if (i < text.size()) {  // an exponent: [eE][+-]digits
    if (text[i] != 'e' && text[i] != 'E') return std::nullopt;
    ++i;
    bool negative = false;
    if (i < text.size() && (text[i] == '+' || text[i] == '-')) negative = text[i++] == '-';
    if (i == text.size()) return std::nullopt;
    int e = 0;
    for (; i < text.size(); ++i) {
      if (text[i] < '0' || text[i] > '9' || e > 1000) return std::nullopt;
      e = e * 10 + (text[i] - '0');
    }
    exp10 += negative ? -e : e;
  }
  if (digits.empty()) return 0;
  const int shift = exp10 + 9;  // ns = digits * 10^shift
  if (shift >= 0) {
    if (static_cast<int>(digits.size()) + shift > 19) return std::nullopt;  // >= 1e19 ns
    std::uint64_t v = 0;  // at most 19 digits: below 1e19 < 2^64
    for (char c : digits) v = v * 10 + (c - '0');
    for (int k = 0; k < shift; ++k) v *= 10;
    if (v > static_cast<std::uint64_t>(kLatestStampNs)) return std::nullopt;
    return static_cast<std::int64_t>(v);
  }
  // Finer than a nanosecond: round to the nearest.
  const int keep = static_cast<int>(digits.size()) + shift;
  if (keep > 19) return std::nullopt;
  std::uint64_t v = 0;  // at most 19 digits: below 1e19 < 2^64
  for (int k = 0; k < keep; ++k) v = v * 10 + (digits[static_cast<std::size_t>(k)] - '0');
  if (keep >= 0 && keep < static_cast<int>(digits.size()) &&
      digits[static_cast<std::size_t>(keep)] >= '5')
    ++v;
  if (v > static_cast<std::uint64_t>(kLatestStampNs)) return std::nullopt;
  return static_cast<std::int64_t>(v);
}

std::string format_seconds_ns(std::int64_t ns) {
  char buf[48];
  const char* sign = ns < 0 ? "-" : "";
  const unsigned long long mag =
      ns < 0 ? 0ULL - static_cast<unsigned long long>(ns) : static_cast<unsigned long long>(ns);
  std::snprintf(buf, sizeof buf, "%s%llu.%09llu", sign, mag / 1'000'000'000ULL,
                mag % 1'000'000'000ULL);
  return buf;
}

std::string time_refusal(std::string_view what, std::string_view text) {
  return std::string(what) + ": '" + std::string(text) +
         "' is not a time in seconds from 0 to 4102444800 (1970 to 2100) ";
}

}  // namespace ecompass::cli
