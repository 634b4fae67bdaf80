// Which topic a sensor's accelerometer and gyroscope samples are taken from, for a subscriber
// of both ecompass/raw/accel + raw/gyro and ecompass/raw/imu (`ecompass reader --imu-topic`):
// a reader run with `both` writes every instant on both, and a core must see it once (a second
// copy would be refused as not increasing in time and counted as a fault). The combined topic is
// preferred once a sample of it has been accepted; the separate ones are taken again when it has
// been silent for `fallback_ns` of the separate samples' time (its reader stopped, another took
// over). Only samples the core accepted move the choice: a refused one (stamped in the future,
// say) is not evidence that the topic carries the sensor. DDS-free, one per sensor;
// tests/unit/imu_source_test.cpp.
//
//   if (!selector.wanted(via, part, stamp)) return;        // a copy: counted
//   if (core.push(...) == kAccepted) selector.accepted(via, part, stamp);
#pragma once

#include <array>
#include <cstdint>
#include <limits>

namespace ecompass::component {

class ImuSourceSelector {
 public:
  enum class Via { kSeparate, kCombined };
  enum class Part { kAccel = 0, kGyro = 1 };

  explicit ImuSourceSelector(std::uint64_t fallback_ns = 500'000'000) : fallback_ns_(fallback_ns) {}

  // Whether to give the core this part of the instant `stamp_ns` that arrived `via` a topic;
  // false: the other topic carries it (counted in duplicates()).
  bool wanted(Via via, Part part, std::int64_t stamp_ns) {
    const auto i = static_cast<std::size_t>(part);
    if (via == Via::kCombined) return stamp_ns > last_separate_[i] || refuse();
    const bool combined_silent = later_by(stamp_ns, last_combined_[i]) > fallback_ns_;
    return !combined_[i] || combined_silent || refuse();
  }

  // The core accepted it: the choice follows.
  void accepted(Via via, Part part, std::int64_t stamp_ns) {
    const auto i = static_cast<std::size_t>(part);
    if (via == Via::kCombined) {
      combined_[i] = true;
      last_combined_[i] = stamp_ns;
    } else {
      combined_[i] = false;
      last_separate_[i] = stamp_ns;
    }
  }

  // The part is taken from the combined topic now.
  bool combined(Part part) const { return combined_[static_cast<std::size_t>(part)]; }
  // Parts not given to the core because the other topic carries (or carried) them.
  std::uint64_t duplicates() const { return duplicates_; }

 private:
  // How much later `a` is than `b`, 0 if it is not; exact for any two int64 (no overflow).
  static std::uint64_t later_by(std::int64_t a, std::int64_t b) {
    return a > b ? static_cast<std::uint64_t>(a) - static_cast<std::uint64_t>(b) : 0;
  }
  bool refuse() {
    ++duplicates_;
    return false;
  }

  static constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::min();
  std::uint64_t fallback_ns_;
  std::array<bool, 2> combined_{};
  std::array<std::int64_t, 2> last_separate_{kNever, kNever};
  std::array<std::int64_t, 2> last_combined_{kNever, kNever};
  std::uint64_t duplicates_ = 0;
};

}  // namespace ecompass::component
