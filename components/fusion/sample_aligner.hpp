// Puts samples from three DDS topics back into time order before they reach the filter.
// Samples of one sensor arrive in order, but the topics interleave arbitrarily; the aligner
// holds each sample for `window` and releases everything older than (newest stamp - window)
// ordered by (stamp, gyro < accel < mag), the order `ecompass fuse` applies within one CSV row,
// so the live filter sees the same sequence as the offline tool.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <set>
#include <tuple>

namespace ecompass::fusion_component {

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
  explicit SampleAligner(std::int64_t window_ns) : window_ns_(window_ns) {}
  // Returns false (sample dropped, counted) when it is older than what was already released.
  bool push(std::int64_t stamp_ns, Input input, const Eigen::Vector3d& value) {
    if (released_any_ && stamp_ns < released_until_) {
      ++late_;
      return false;
    }
    pending_.insert({stamp_ns, input, arrivals_++, value});
    newest_ = std::max(newest_, stamp_ns);
    return true;
  }
  // Releases samples older than newest - window (all of them when `flush`), in order.
  template <typename Fn>
  void release(Fn&& fn, bool flush = false) {
    while (!pending_.empty()) {
      auto it = pending_.begin();
      if (!flush && it->stamp_ns > newest_ - window_ns_) break;
      AlignedSample s = *it;
      pending_.erase(it);
      released_until_ = s.stamp_ns;
      released_any_ = true;
      fn(s);
    }
  }
  std::uint64_t late() const { return late_; }
  std::size_t pending() const { return pending_.size(); }

 private:
  std::int64_t window_ns_;
  std::multiset<AlignedSample> pending_;
  std::int64_t newest_ = INT64_MIN;
  std::int64_t released_until_ = INT64_MIN;
  bool released_any_ = false;
  std::uint64_t arrivals_ = 0, late_ = 0;
};

}  // namespace ecompass::fusion_component
