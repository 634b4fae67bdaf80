// LateDelivery: whether a sample reached this process long after it was written, from its
// source and reception timestamps (DDS SampleInfo). A fusion stopped for seconds (SIGSTOP, a
// paused VM, a host stalled by swap) finds its inputs queued when it runs again; its headings
// of those instants, written then, took the topic's ownership back from the standby that had
// served meanwhile and gave every subscriber a heading seconds old (a 6 s stall: a jump of 64
// deg into the past, flagged as fresh). The fusion withholds a heading computed from a late
// sample instead (still feeding the sample to its filter).
//
// The two timestamps come from two hosts' clocks, so the delay itself says nothing: the
// detector compares it with the smallest delay seen from the same writer (its baseline, the
// clocks' offset plus the transport's floor). A delay above the baseline by more than
// `max_excess` is late. The baseline follows a slow drift (it rises by `rise_per_s` seconds per
// second) and a clock step: a delay that stays late for `step_after` (reception time) is the
// writer's clock stepped, not a backlog (a stalled fusion drains its queue in well under a
// second), and becomes the new baseline.
#pragma once

#include <cstdint>

namespace ecompass::component {

struct LateDeliveryParams {
  std::int64_t max_excess_ns = 1'000'000'000;  // later than the baseline by this: late
  double rise_per_s = 0.001;                   // baseline drift allowed, s per s (1000 ppm)
  std::int64_t step_after_ns = 3'000'000'000;  // late this long: a clock step, re-baselined
};

class LateDelivery {
 public:
  LateDelivery() = default;  // not explicit: an array of them is value-initialised (clang)
  explicit LateDelivery(LateDeliveryParams params) : params_(params) {}

  // A sample written at `source_ns` (the writer's clock) and received at `reception_ns` (this
  // host's): true when it came late.
  bool late(std::int64_t source_ns, std::int64_t reception_ns) {
    const std::int64_t delay = reception_ns - source_ns;
    if (!have_baseline_) return start(delay, reception_ns);
    const double since = static_cast<double>(reception_ns - last_reception_ns_);
    last_reception_ns_ = reception_ns;
    if (since > 0.0) baseline_ += static_cast<std::int64_t>(since * params_.rise_per_s);
    if (delay <= baseline_ + params_.max_excess_ns) {
      late_ = false;
      if (delay < baseline_) baseline_ = delay;
      return false;
    }
    if (!late_) {
      late_ = true;
      late_since_ns_ = reception_ns;
    }
    if (reception_ns - late_since_ns_ < params_.step_after_ns) return true;
    return start(delay, reception_ns);  // a step of the writer's clock
  }

  void reset() {
    have_baseline_ = false;
    late_ = false;
  }

 private:
  bool start(std::int64_t delay, std::int64_t reception_ns) {
    have_baseline_ = true;
    baseline_ = delay;
    last_reception_ns_ = reception_ns;
    late_ = false;
    return false;
  }

  // Plain members with flags, not std::optional: GCC 12 warned that a copied optional "may be
  // used uninitialized" (a false positive) in every file that includes this one.
  LateDeliveryParams params_{};
  bool have_baseline_ = false;
  std::int64_t baseline_ = 0;  // ns, while have_baseline_
  std::int64_t last_reception_ns_ = 0;
  bool late_ = false;
  std::int64_t late_since_ns_ = 0;  // ns, while late_
};

}  // namespace ecompass::component
