#include "ecompass/transport/can_frame.hpp"

#include <algorithm>

namespace ecompass::transport {

bool operator==(const CanFrame& a, const CanFrame& b) {
  if (a.id != b.id || a.extended != b.extended || a.fd != b.fd || a.brs != b.brs ||
      a.esi != b.esi || a.remote != b.remote || a.error != b.error || a.len != b.len ||
      a.stamp_ns != b.stamp_ns) {
    return false;
  }
  if (a.remote) return true;
  const std::size_t n = std::min<std::size_t>(a.len, kMaxFdData);
  return std::equal(a.data.begin(), a.data.begin() + static_cast<std::ptrdiff_t>(n),
                    b.data.begin());
}

}  // namespace ecompass::transport
