// Kernel receive filters in candump's syntax, parsed by a pure function (unit-tested without any
// CAN hardware) and applied by SocketCanReceiver through CAN_RAW_FILTER / CAN_RAW_ERR_FILTER.
//
// Syntax (as candump(1), the part after "can0,"), comma separated:
//   <id>:<mask>   accept when  received_id & mask == id & mask
//   <id>~<mask>   accept when  received_id & mask != id & mask   (CAN_INV_FILTER)
//   #<err_mask>   error frames to receive (CAN_ERR_* class bits; see <linux/can/error.h>)
//   j or J        all filters must match (CAN_RAW_JOIN_FILTERS) instead of any
// Values are hexadecimal. An id written with 8 digits (e.g. 12345678:1FFFFFFF) is a 29-bit
// filter (CAN_EFF_FLAG added), as candump does; mask bits for EFF/RTR may be given explicitly.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "ecompass/expected.hpp"

namespace ecompass::transport {

struct CanFilter {
  // Raw kernel values (struct can_filter): can_id may carry CAN_EFF_FLAG (0x80000000),
  // CAN_RTR_FLAG (0x40000000) and CAN_INV_FILTER (0x20000000); can_mask never carries
  // CAN_ERR_FLAG (cleared as candump does).
  std::uint32_t can_id = 0;
  std::uint32_t can_mask = 0;

  bool inverted() const { return (can_id & 0x20000000u) != 0; }
  // True when a frame with raw kernel id `raw_id` (flags included) passes this one filter, the
  // way the kernel evaluates it (net/can/af_can.c).
  bool matches(std::uint32_t raw_id) const;
};

struct CanFilterSet {
  // Data-frame filters; empty: every data frame is received (as candump: a list holding only an
  // error mask keeps all data frames; write 0~0 to receive none).
  std::vector<CanFilter> filters;
  std::uint32_t error_mask = 0;  // CAN_RAW_ERR_FILTER; 0: no error frames
  bool join = false;             // CAN_RAW_JOIN_FILTERS

  // Whether a data frame with raw kernel id `raw_id` would be delivered (for tests and for
  // filtering log replays in user space the same way the kernel would).
  bool accepts(std::uint32_t raw_id) const;
};

// The filter set, or "filter 2 ('12x:7FF'): ...".
using CanFilterParseResult = Expected<CanFilterSet>;

// Parses a comma-separated candump filter list. An empty string gives an empty set (accept all
// data frames, no error frames).
CanFilterParseResult parse_can_filters(std::string_view text);

// Writes the set back in candump syntax (parse_can_filters(format_can_filters(s)) == s).
std::string format_can_filters(const CanFilterSet& set);

}  // namespace ecompass::transport
