// Checked assignment into the IDL's bounded members. fastcdr throws (and kills the writer) on an
// over-long string or sequence, and fixed_string silently truncates: writers go through these
// helpers, which refuse an over-long value with a message naming the field.
#pragma once

#include <cstddef>
#include <fastrtps/utils/fixed_size_string.hpp>
#include <string>
#include <string_view>
#include <vector>

namespace ecompass::dds {

// Copies `value` into `field` if it fits; else leaves `field` unchanged and returns false with
// `error` set to "<name>: N bytes, at most M".
template <std::size_t N>
bool assign_bounded(eprosima::fastrtps::fixed_string<N>& field, std::string_view value,
                    std::string_view name, std::string* error = nullptr) {
  if (value.size() > N) {
    if (error) {
      *error = std::string(name) + ": " + std::to_string(value.size()) + " bytes, at most " +
               std::to_string(N);
    }
    return false;
  }
  field = std::string(value);
  return true;
}

// Same for a bounded sequence<T, N>.
template <typename T>
bool check_bounded(const std::vector<T>& seq, std::size_t bound, std::string_view name,
                   std::string* error = nullptr) {
  if (seq.size() > bound) {
    if (error) {
      *error = std::string(name) + ": " + std::to_string(seq.size()) + " elements, at most " +
               std::to_string(bound);
    }
    return false;
  }
  return true;
}

}  // namespace ecompass::dds
