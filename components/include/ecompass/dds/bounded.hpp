// Checked assignment into the IDL's bounded members. fastcdr throws (and kills the writer) on an
// over-long string or sequence, and fixed_string silently truncates: writers go through these
// helpers, which refuse an over-long value with a message naming the field.
#pragma once

#include <cstddef>
#include <fastrtps/utils/fixed_size_string.hpp>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "ecompass/expected.hpp"

namespace ecompass::dds {

// Copies `value` into `field` if it fits; else leaves `field` unchanged and says
// "<name>: N bytes, at most M".
template <std::size_t N>
Expected<void> assign_bounded(eprosima::fastrtps::fixed_string<N>& field, std::string_view value,
                              std::string_view name) {
  if (value.size() > N)
    return Unexpected(std::string(name) + ": " + std::to_string(value.size()) + " bytes, at most " +
                      std::to_string(N));
  field = std::string(value);
  return {};
}

// The same for a value bounded before it got here (--id and --sensor-id are checked when parsed,
// a key read from a sample is as long as its own bounded field): one that does not fit is a bug,
// thrown as std::logic_error instead of being published empty or cut.
template <std::size_t N>
void assign_prechecked(eprosima::fastrtps::fixed_string<N>& field, std::string_view value,
                       std::string_view name) {
  if (auto assigned = assign_bounded(field, value, name); !assigned)
    throw std::logic_error(assigned.error());
}

// Whether a bounded sequence<T, N> holds `seq`: "<name>: N elements, at most M" when not.
template <typename T>
Expected<void> check_bounded(const std::vector<T>& seq, std::size_t bound, std::string_view name) {
  if (seq.size() > bound)
    return Unexpected(std::string(name) + ": " + std::to_string(seq.size()) +
                      " elements, at most " + std::to_string(bound));
  return {};
}

}  // namespace ecompass::dds
