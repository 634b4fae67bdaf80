// Which topic a sensor's accelerometer and gyroscope samples are taken from, for a subscriber
// of both ecompass/raw/accel + raw/gyro and ecompass/raw/imu (`ecompass reader --imu-topic`):
// a reader run with `both` writes every instant on both, and a core must see it once (a second
// copy would be refused as not increasing in time and counted as a fault). The combined topic is
// preferred once heard from; the separate ones are taken again when it has been silent for
// `fallback_ns` of the separate samples' time (its reader stopped, another took over). DDS-free,
// one per sensor; tests/unit/imu_source_test.cpp.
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

  // Whether to use this part of the instant `stamp_ns` that arrived `via` a topic; false: the
  // other topic carries it (counted in duplicates()).
  bool take(Via via, Part part, std::int64_t stamp_ns) {
    const auto i = static_cast<std::size_t>(part);
    if (via == Via::kCombined) {
      combined_[i] = true;
      last_combined_[i] = stamp_ns;
      if (stamp_ns <= last_separate_[i]) return refuse();  // already taken from the separate one
      return true;
    }
    if (combined_[i] && later_by(stamp_ns, last_combined_[i]) > fallback_ns_) combined_[i] = false;
    if (combined_[i]) return refuse();
    last_separate_[i] = stamp_ns;
    return true;
  }

  // The part is taken from the combined topic now.
  bool combined(Part part) const { return combined_[static_cast<std::size_t>(part)]; }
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
