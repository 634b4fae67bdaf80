#include "ecompass/transport/can_filter.hpp"

#include <charconv>
#include <cstdio>

namespace ecompass::transport {
namespace {

constexpr std::uint32_t kEffFlag = 0x80000000u;    // CAN_EFF_FLAG
constexpr std::uint32_t kRtrFlag = 0x40000000u;    // CAN_RTR_FLAG
constexpr std::uint32_t kErrFlag = 0x20000000u;    // CAN_ERR_FLAG
constexpr std::uint32_t kInvFilter = 0x20000000u;  // CAN_INV_FILTER (same bit, in can_id)
constexpr std::uint32_t kSffMask = 0x7FFu;

bool parse_hex32(std::string_view s, std::uint32_t& value) {
  if (s.empty() || s.size() > 8) return false;
  auto res = std::from_chars(s.data(), s.data() + s.size(), value, 16);
  return res.ec == std::errc() && res.ptr == s.data() + s.size();
}

std::string hex(std::uint32_t v, int width) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%0*X", width, v);
  return buf;
}

}  // namespace

bool CanFilter::matches(std::uint32_t raw_id) const {
  // Normalisation as in net/can/af_can.c (find_rcv_list): an SFF-only filter ignores EFF id bits,
  // and the comparison is on the masked id.
  std::uint32_t mask = can_mask & ~kErrFlag;
  std::uint32_t id = can_id & ~kInvFilter;
  if ((mask & kEffFlag) && !(id & kEffFlag)) mask &= (kSffMask | kEffFlag | kRtrFlag);
  const bool equal = (raw_id & mask) == (id & mask);
  return inverted() ? !equal : equal;
}

bool CanFilterSet::accepts(std::uint32_t raw_id) const {
  if (filters.empty()) return true;
  if (join) {
    for (const auto& f : filters)
      if (!f.matches(raw_id)) return false;
    return true;
  }
  for (const auto& f : filters)
    if (f.matches(raw_id)) return true;
  return false;
}

CanFilterParseResult parse_can_filters(std::string_view text) {
  CanFilterSet set;
  std::size_t index = 0;
  std::size_t pos = 0;
  if (text.empty()) return set;
  while (pos <= text.size()) {
    std::size_t comma = text.find(',', pos);
    if (comma == std::string_view::npos) comma = text.size();
    std::string_view item = text.substr(pos, comma - pos);
    ++index;
    auto fail = [&](const std::string& why) {
      return CanFilterParseResult(
          Unexpected("filter " + std::to_string(index) + " ('" + std::string(item) + "'): " + why));
    };
    if (item.empty()) return fail("empty filter (two commas or a trailing comma)");
    if (item == "j" || item == "J") {
      set.join = true;
    } else if (item.front() == '#') {
      std::uint32_t mask = 0;
      if (!parse_hex32(item.substr(1), mask))
        return fail("error mask must be '#' followed by 1-8 hex digits");
      set.error_mask = mask;
    } else {
      std::size_t sep = item.find_first_of(":~");
      if (sep == std::string_view::npos)
        return fail("expected <id>:<mask>, <id>~<mask>, #<error mask> or j");
      std::string_view id_text = item.substr(0, sep);
      std::string_view mask_text = item.substr(sep + 1);
      CanFilter f;
      if (!parse_hex32(id_text, f.can_id)) return fail("id is not 1-8 hex digits");
      if (!parse_hex32(mask_text, f.can_mask)) return fail("mask is not 1-8 hex digits");
      f.can_mask &= ~kErrFlag;  // as candump: the error flag is never part of a data filter
      // candump: an id written with 8 digits is an extended-frame filter.
      if (id_text.size() == 8) f.can_id |= kEffFlag;
      if (item[sep] == '~') f.can_id |= kInvFilter;
      set.filters.push_back(f);
    }
    pos = comma + 1;
    if (comma == text.size()) break;
  }
  return set;
}

std::string format_can_filters(const CanFilterSet& set) {
  std::string out;
  auto add = [&](const std::string& item) {
    if (!out.empty()) out += ',';
    out += item;
  };
  for (const auto& f : set.filters) {
    const bool eff = (f.can_id & kEffFlag) != 0;
    const std::uint32_t id = f.can_id & ~(kInvFilter | kEffFlag);
    // An 8-digit id re-creates the EFF flag on parsing; otherwise use 3 digits (SFF) or the
    // shortest form that still has fewer than 8 digits.
    std::string id_text = eff ? hex(id, 8) : hex(id, 3);
    if (!eff && id_text.size() >= 8) id_text = id_text.substr(id_text.size() - 7);
    add(id_text + (f.inverted() ? "~" : ":") + hex(f.can_mask, 3));
  }
  if (set.error_mask != 0) add("#" + hex(set.error_mask, 8));
  if (set.join) add("j");
  return out;
}

}  // namespace ecompass::transport
