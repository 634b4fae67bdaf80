#include "ecompass/sim/pacer.hpp"

#include <thread>

namespace ecompass::sim {

std::chrono::steady_clock::time_point Pacer::due(std::int64_t stamp_ns) {
  if (!first_stamp_) {
    first_stamp_ = stamp_ns;
    start_ = std::chrono::steady_clock::now();
  }
  const double offset = static_cast<double>(stamp_ns - *first_stamp_) / speed_;
  // A due time the steady clock cannot hold (a gap of a year replayed at --speed 0.001 is 1000
  // years of nanoseconds, past int64) saturates to the clock's end: the frame waits until the run
  // is stopped, as it would for real. Converting the double unchecked was undefined behaviour and
  // sent the frame at once.
  using Clock = std::chrono::steady_clock;
  const double headroom = static_cast<double>((Clock::time_point::max() - start_).count());
  if (!(offset < headroom)) return Clock::time_point::max();
  return start_ + std::chrono::duration_cast<Clock::duration>(
                      std::chrono::nanoseconds(static_cast<std::int64_t>(offset)));
}

std::chrono::nanoseconds Pacer::wait_until_due(std::int64_t stamp_ns) {
  const auto deadline = due(stamp_ns);
  std::this_thread::sleep_until(deadline);
  const auto late = std::chrono::steady_clock::now() - deadline;
  return late.count() > 0 ? std::chrono::duration_cast<std::chrono::nanoseconds>(late)
                          : std::chrono::nanoseconds(0);
}

}  // namespace ecompass::sim
