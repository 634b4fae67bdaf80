// Stamps as text: seconds with a decimal fraction <-> int64 nanoseconds since the Unix epoch,
// exactly (no double in between), within the project's time range (README, "Time rules").
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace ecompass::cli {

// The valid range of a stamp: 1970-01-01T00:00:00Z to 2100-01-01T00:00:00Z, in ns.
inline constexpr std::int64_t kEarliestStampNs = 0;
inline constexpr std::int64_t kLatestStampNs = 4'102'444'800LL * 1'000'000'000LL;

// Parses a decimal number of seconds ("1700000000.123456789", "0.5", "1.5e-3", a leading '+')
// into ns, exactly; digits finer than 1 ns are rounded to the nearest. Returns nullopt for
// anything else: a '-' sign, "nan", "inf", hex, a value outside [kEarliestStampNs, kLatestStampNs].
std::optional<std::int64_t> parse_seconds_ns(std::string_view text);

// "S.FFFFFFFFF": exactly 9 decimals, so parse_seconds_ns(format_seconds_ns(t)) == t.
std::string format_seconds_ns(std::int64_t ns);

// The error for a time value `text` of `what` that parse_seconds_ns refused.
std::string time_refusal(std::string_view what, std::string_view text);

}  // namespace ecompass::cli
