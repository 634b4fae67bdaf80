// Wall-clock pacing of simulated frames for live output: the first stamp is due at once, each
// later one when its offset from the first has elapsed on the steady clock (absolute deadlines,
// so the pace does not drift however long sending takes).
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>

namespace ecompass::sim {

class Pacer {
 public:
  // `speed` > 0: 2.0 runs twice as fast as real time (callers refuse 0 and below; taken as 1.0).
  explicit Pacer(double speed = 1.0) : speed_(speed > 0.0 ? speed : 1.0) {}

  // Sleeps until the frame stamped `stamp_ns` is due. Returns how late it is (>= 0) once due.
  std::chrono::nanoseconds wait_until_due(std::int64_t stamp_ns);
  // When the frame stamped `stamp_ns` is due on the steady clock; the clock's time_point::max()
  // when that is further off than the clock can count (it never comes).
  std::chrono::steady_clock::time_point due(std::int64_t stamp_ns);

 private:
  double speed_;
  std::optional<std::int64_t> first_stamp_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace ecompass::sim
