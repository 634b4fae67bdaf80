// Puts samples from three DDS topics back into time order before they reach the filter.
// Samples of one sensor arrive in order, but the topics interleave arbitrarily (the calibrated
// magnetometer takes one hop more). The aligner keeps a watermark per input, the newest stamp it
// has delivered, and releases pending samples up to the lowest watermark of the inputs that are
// live, ordered by (stamp, gyro < accel < mag): the order `ecompass fuse` applies within one CSV
// row, so the live filter sees the same sequence as the offline tool, even for a log replayed
// as fast as possible. An input silent for `hold` (wall time) stops holding the others back; at
// start-up nothing is released until all three inputs spoke or 2 x hold passed (no gyroscope).
#pragma once

#include <Eigen/Core>
#include <array>
#include <chrono>
#include <cstdint>
#include <set>
#include <tuple>

namespace ecompass::fusion {

enum class Input : int { kGyro = 0, kAccel = 1, kMag = 2 };

struct AlignedSample {
  std::int64_t stamp_ns;
  Input input;
  std::uint64_t arrival;  // tie-breaker: arrival order
  Eigen::Vector3d value;
  bool operator<(const AlignedSample& o) const {
    return std::tie(stamp_ns, input, arrival) < std::tie(o.stamp_ns, o.input, o.arrival);
  }
};

class SampleAligner {
 public:
  using Clock = std::chrono::steady_clock;
  explicit SampleAligner(Clock::duration hold) : hold_(hold) {}

  // Returns false (sample dropped, counted) when it is older than what was already released.
  bool push(std::int64_t stamp_ns, Input input, const Eigen::Vector3d& value,
            Clock::time_point now = Clock::now()) {
    auto& w = inputs_[static_cast<std::size_t>(input)];
    if (!started_) {
      started_ = true;
      first_arrival_ = now;
    }
    w.seen = true;
    w.newest = std::max(w.newest, stamp_ns);
    w.last_arrival = now;
    if (released_any_ && stamp_ns < released_until_) {
      ++late_;
      return false;
    }
    pending_.insert({stamp_ns, input, arrivals_++, value});
    return true;
  }

  // Releases, in order, the samples every live input has caught up with (all when `flush`).
  // Returns the watermark: every time step up to it is complete (INT64_MIN: none yet).
  template <typename Fn>
  std::int64_t release(Fn&& fn, bool flush = false, Clock::time_point now = Clock::now()) {
    // At start-up an input may simply not have spoken yet: wait for all three, or for 2 x hold.
    const bool all_seen = inputs_[0].seen && inputs_[1].seen && inputs_[2].seen;
    if (!flush && !all_seen && (!started_ || now - first_arrival_ < 2 * hold_)) return INT64_MIN;
    std::int64_t limit = INT64_MAX;
    bool any_live = false;
    for (const auto& w : inputs_) {
      if (!w.seen || now - w.last_arrival > hold_) continue;
      any_live = true;
      limit = std::min(limit, w.newest);
    }
    if (!any_live) limit = INT64_MAX;  // everything silent: nothing to wait for
    while (!pending_.empty()) {
      auto it = pending_.begin();
      if (!flush && it->stamp_ns > limit) break;
      AlignedSample s = *it;
      pending_.erase(it);
      released_until_ = s.stamp_ns;
      released_any_ = true;
      fn(s);
    }
    return flush ? INT64_MAX : limit;
  }
  std::uint64_t late() const { return late_; }
  std::size_t pending() const { return pending_.size(); }

 private:
  struct Watermark {
    bool seen = false;
    std::int64_t newest = INT64_MIN;
    Clock::time_point last_arrival{};
  };
  Clock::duration hold_;
  bool started_ = false;
  Clock::time_point first_arrival_{};
  std::array<Watermark, 3> inputs_{};
  std::multiset<AlignedSample> pending_;
  std::int64_t released_until_ = INT64_MIN;
  bool released_any_ = false;
  std::uint64_t arrivals_ = 0, late_ = 0;
};

}  // namespace ecompass::fusion
