#include "ecompass/fusion/fusion_core.hpp"

#include <chrono>

#include "ecompass/fusion/heading_flags.hpp"

namespace ecompass::fusion {

namespace {

constexpr const char* kInputNames[3] = {"gyro", "accel", "mag"};

SampleAligner::Clock::duration seconds(double s) {
  return std::chrono::duration_cast<SampleAligner::Clock::duration>(
      std::chrono::duration<double>(s));
}

}  // namespace

FusionCounters& FusionCounters::operator+=(const FusionCounters& o) {
  for (std::size_t i = 0; i < in.size(); ++i) in[i] += o.in[i];
  headings_out += o.headings_out;
  late_samples += o.late_samples;
  stale_events += o.stale_events;
  filter_resets += o.filter_resets;
  saturated += o.saturated;
  rejected += o.rejected;
  return *this;
}

FusionCore::FusionCore(const FusionCoreParams& params, HeadingSink heading, NoticeSink notice)
    : params_(params),
      heading_(std::move(heading)),
      notice_(std::move(notice)),
      estimator_(params.estimator),
      check_(params.input, {params.max_abs_rate_radps, params.max_abs_specific_force_mps2,
                            params.max_abs_field_uT}),
      aligner_(seconds(params.align_window_s)) {}

void FusionCore::notice(bool warning, const std::string& text) const {
  if (notice_) notice_(warning, text);
}

void FusionCore::set_magnetic_reference(double field_uT, double dip_deg) {
  estimator_.set_magnetic_reference(field_uT, dip_deg);
}

InputVerdict FusionCore::push(const FusionSample& s, std::int64_t wall_now_ns,
                              Clock::time_point now) {
  const auto index = static_cast<std::size_t>(s.input);
  ++counters_.in[index];
  bool first = false;
  const InputVerdict v = check_.check(index, s.stamp_ns, s.value, wall_now_ns, &first);
  if (v != InputVerdict::kAccepted) {
    if (first) {
      notice(true, std::string(kInputNames[index]) + " sample stamped " +
                       std::to_string(s.stamp_ns) + " ns refused (" + to_string(v) +
                       "); further refusals are only counted");
    }
    return v;
  }
  auto& w = watch_[index];
  w.seen = true;
  w.last = now;
  if (w.stale) {
    w.stale = false;
    notice(false, std::string("input ") + kInputNames[index] + " is back");
  }
  if (s.input == Input::kMag && s.mag_calibrated == uncalibrated_) {
    uncalibrated_ = !s.mag_calibrated;
    estimator_.set_mag_calibrated(s.mag_calibrated);
  }
  if (s.saturated && s.input != Input::kGyro) {
    ++counters_.saturated;
    return v;
  }
  aligner_.push(s.stamp_ns, s.input, s.value, now);
  return v;
}

// One heading per time step, written as soon as every sample of its stamp went into the filter:
// at the next stamp, or when the aligner's watermark says the step is complete.
void FusionCore::feed(const AlignedSample& s) {
  if (s.stamp_ns != current_stamp_ && !current_written_) write_heading();
  if (s.stamp_ns != current_stamp_) current_written_ = false;
  current_stamp_ = s.stamp_ns;
  switch (s.input) {
    case Input::kGyro:
      estimator_.update_gyro(s.stamp_ns, s.value);
      break;
    case Input::kAccel:
      estimator_.update_accel(s.stamp_ns, s.value);
      break;
    case Input::kMag:
      estimator_.update_mag(s.stamp_ns, s.value);
      break;
  }
}

void FusionCore::release(Clock::time_point now) {
  const std::int64_t complete =
      aligner_.release([this](const AlignedSample& s) { feed(s); }, false, now);
  if (complete >= current_stamp_ && !current_written_) write_heading();
}

void FusionCore::flush(Clock::time_point now) {
  aligner_.release([this](const AlignedSample& s) { feed(s); }, true, now);
  if (!current_written_) write_heading();
}

std::uint32_t FusionCore::extra_flags() const {
  return (any_stale() ? kFlagStaleInput : 0u) | (uncalibrated_ ? kFlagUncalibrated : 0u);
}

void FusionCore::write_heading() {
  current_written_ = true;
  const AttitudeEstimate e = estimator_.estimate();
  if (e.diverged) {
    // Never published: a restarted filter initialises again from the next samples (flagged
    // INITIALIZING), where a non-finite one would never recover.
    ++counters_.filter_resets;
    notice(true,
           "the filter's state became non-finite (its parameters are outside the range "
           "it works in); restarted it");
    estimator_.reset();
    return;
  }
  if (!e.valid) return;
  last_ = e;
  last_flags_ = e.flags | extra_flags();
  have_last_ = true;
  ++counters_.headings_out;
  if (heading_) heading_(last_, last_flags_);
}

void FusionCore::check_stale(Clock::time_point now, const std::array<bool, 3>& lost) {
  const auto stale_after = seconds(params_.stale_after_s);
  bool newly_stale = false;
  for (std::size_t i = 0; i < watch_.size(); ++i) {
    auto& w = watch_[i];
    if (!w.seen || w.stale || !(lost[i] || now - w.last > stale_after)) continue;
    w.stale = true;
    newly_stale = true;
    ++counters_.stale_events;
    notice(true, std::string("input ") + kInputNames[i] + " is stale (" +
                     (lost[i] ? "writer liveliness lost" : "deadline missed") + ")");
  }
  if (!any_stale() || !have_last_) return;
  if (!newly_stale && now - last_stale_publish_ <= stale_after) return;
  // The newest real estimate, flagged.
  last_flags_ |= kFlagStaleInput;
  ++counters_.headings_out;
  last_stale_publish_ = now;
  if (heading_) heading_(last_, last_flags_);
}

bool FusionCore::any_stale() const {
  for (const auto& w : watch_) {
    if (w.stale) return true;
  }
  return false;
}

std::string FusionCore::stale_inputs() const {
  std::string names;
  for (std::size_t i = 0; i < watch_.size(); ++i) {
    if (watch_[i].stale) names += std::string(names.empty() ? "" : ",") + kInputNames[i];
  }
  return names;
}

FusionCounters FusionCore::counters() const {
  FusionCounters c = counters_;
  c.late_samples = aligner_.late();
  c.rejected = check_.rejections();
  return c;
}

}  // namespace ecompass::fusion
