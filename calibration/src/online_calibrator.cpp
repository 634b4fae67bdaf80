#include "ecompass/calibration/online_calibrator.hpp"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <cmath>

#include "ecompass/calibration/calibration_check.hpp"
#include "ecompass/calibration/coverage.hpp"

namespace ecompass::calibration {

double OnlineCalibrator::separation_scale() const {
  if (current_) return current_->fit.calibration.field_uT;
  if (buffer_.size() < 10) return 50.0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& s : buffer_) mean += s.mag_uT;
  mean /= static_cast<double>(buffer_.size());
  double ss = 0.0;
  for (const auto& s : buffer_) ss += (s.mag_uT - mean).squaredNorm();
  // Floor at the weakest field the fit accepts: a module at rest (a parked vehicle) spreads its
  // readings only by noise, and without a floor every noisy repeat would be kept and refitted.
  return std::max(std::sqrt(ss / static_cast<double>(buffer_.size())), params_.fit.min_field_uT);
}

bool OnlineCalibrator::near_duplicate(const Eigen::Vector3d& mag) const {
  double d = params_.min_separation_pct / 100.0 * separation_scale();
  if (const double sigma = noise_.sigma_uT(); std::isfinite(sigma))
    d = std::max(d, params_.noise_separation * sigma);
  const double d2 = d * d;
  for (const auto& s : buffer_) {
    if ((s.mag_uT - mag).squaredNorm() < d2) return true;
  }
  return false;
}

OnlineCalibrator::Event OnlineCalibrator::add(std::int64_t time_ns, const Eigen::Vector3d& mag_uT,
                                              const Eigen::Vector3d* accel_mps2) {
  ++fed_;
  noise_.update(time_ns, mag_uT);
  if (!mag_uT.allFinite() || near_duplicate(mag_uT)) return Event::kDropped;
  Sample s;
  s.time_ns = time_ns;
  s.mag_uT = mag_uT;
  if (accel_mps2 && accel_mps2->allFinite()) s.accel_mps2 = *accel_mps2;
  const std::size_t cap = std::max<std::size_t>(params_.capacity, 1);
  if (buffer_.size() < cap) {
    buffer_.push_back(s);
  } else {
    buffer_[next_slot_ % cap] = s;
    next_slot_ = (next_slot_ + 1) % cap;
  }
  ++since_refit_;
  const bool first = !current_ && refits_ == 0;
  if (buffer_.size() >= params_.min_samples &&
      (first ? since_refit_ >= params_.min_samples || buffer_.size() == params_.min_samples
             : since_refit_ >= params_.refit_interval)) {
    return Event::kRefitDue;
  }
  return Event::kKept;
}

OnlineCalibrator::Event OnlineCalibrator::update(std::int64_t time_ns,
                                                 const Eigen::Vector3d& mag_uT,
                                                 const Eigen::Vector3d* accel_mps2) {
  const Event e = add(time_ns, mag_uT, accel_mps2);
  return e == Event::kRefitDue ? refit(time_ns) : e;
}

double OnlineCalibrator::aged_score(std::int64_t now_ns) const {
  if (!current_) return std::numeric_limits<double>::infinity();
  const double age_s = std::max(0.0, static_cast<double>(now_ns - current_->accepted_ns) * 1e-9);
  return current_->fit.metrics.heading_uncertainty_deg * std::exp(age_s / params_.aging_time_s);
}

OnlineCalibrator::Event OnlineCalibrator::refit(std::int64_t now_ns) {
  return finish_refit(take_refit_job().run(), now_ns);
}

OnlineCalibrator::RefitJob OnlineCalibrator::take_refit_job() {
  since_refit_ = 0;
  ++refits_;
  RefitJob job;
  job.fit = params_.fit;
  bool any_accel = false;
  for (const auto& s : buffer_) {
    job.mag_uT.push_back(s.mag_uT);
    job.accel_mps2.push_back(s.accel_mps2);
    any_accel = any_accel || s.accel_mps2.allFinite();
  }
  if (!any_accel) job.accel_mps2.clear();
  return job;
}

FitResult OnlineCalibrator::RefitJob::run() const {
  return EllipsoidFit(fit).fit(mag_uT, accel_mps2);
}

OnlineCalibrator::Event OnlineCalibrator::finish_refit(FitResult r, std::int64_t now_ns) {
  last_reason_ = r.reason;
  if (!r.accepted()) {
    ++rejected_;
    return Event::kRefitKept;
  }
  // A fit graded poor may have an unbounded predicted error (infinite when the prediction is
  // degenerate): no heading it gives means anything, and a state holding it would be refused.
  const double u = r.metrics.heading_uncertainty_deg;
  if (!(u >= 0.0 && u <= kMaxHeadingUncertaintyDeg)) {
    ++rejected_;
    last_reason_ =
        fmt::format("predicted heading uncertainty {} deg is not within 0-{} deg: not used", u,
                    kMaxHeadingUncertaintyDeg);
    return Event::kRefitKept;
  }
  if (!current_ || r.metrics.heading_uncertainty_deg < aged_score(now_ns)) {
    current_ = Current{std::move(r), now_ns};
    ++accepted_;
    return Event::kAccepted;
  }
  return Event::kRefitKept;
}

OnlineCalibrator::Progress OnlineCalibrator::progress() const {
  Progress p;
  p.fed = fed_;
  p.samples = buffer_.size();
  p.calibrated = current_.has_value();
  p.refits = refits_;
  p.accepted = accepted_;
  p.rejected = rejected_;
  p.last_reason = last_reason_;
  p.noise_uT = noise_.sigma_uT();
  std::vector<Eigen::Vector3d> dirs;
  if (current_) {
    p.fit_error_pct = current_->fit.metrics.fit_error_pct;
    p.heading_uncertainty_deg = current_->fit.metrics.heading_uncertainty_deg;
    for (const auto& s : buffer_) dirs.push_back(current_->fit.calibration.apply(s.mag_uT));
  } else if (!buffer_.empty()) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& s : buffer_) mean += s.mag_uT;
    mean /= static_cast<double>(buffer_.size());
    for (const auto& s : buffer_) dirs.push_back(s.mag_uT - mean);
  }
  p.coverage_pct = coverage_percent(dirs);
  return p;
}

void OnlineCalibrator::reset() {
  *this = OnlineCalibrator(params_);
}

OnlineCalibrator::State OnlineCalibrator::getState() const {
  return State{buffer_,   next_slot_, since_refit_, fed_,    refits_,
               accepted_, rejected_,  last_reason_, current_};
}

namespace {

// How far a sphere's soft iron may be from the identity: the fit makes it w / cbrt(det w) with
// w a multiple of the identity, exact to rounding (1e-15).
constexpr double kSphereSoftIronTolerance = 1e-6;

// Why `state` cannot be the state of a calibrator, or empty.
std::string state_problem(const OnlineCalibrator::State& state) {
  const CalibrationLimits limits;
  const double max_reading_uT = limits.max_hard_iron_uT + limits.max_field_uT;
  for (std::size_t i = 0; i < state.buffer.size(); ++i) {
    const auto& s = state.buffer[i];
    if (!(s.mag_uT.cwiseAbs().maxCoeff() <= max_reading_uT)) {
      return fmt::format("sample {}: magnetometer reading not finite or beyond {:g} uT", i,
                         max_reading_uT);
    }
    if (!s.accel_mps2.allFinite() && !s.accel_mps2.array().isNaN().all()) {
      return fmt::format("sample {}: accelerometer reading partly non-finite", i);
    }
  }
  if (state.accepted + state.rejected > state.refits) {
    return fmt::format("counters contradict each other: {} accepted + {} rejected of {} refits",
                       state.accepted, state.rejected, state.refits);
  }
  if (state.refits > state.fed || state.buffer.size() > state.fed ||
      state.since_refit > state.fed) {
    return fmt::format(
        "counters contradict each other: {} readings fed, {} kept, {} refits, {} since the last",
        state.fed, state.buffer.size(), state.refits, state.since_refit);
  }
  if (state.current) {
    if (state.accepted == 0) return "a current calibration but no accepted refit";
    const FitResult& f = state.current->fit;
    if (f.model == Model::kAuto) return "current calibration: model is not sphere, diag or full";
    if (auto e = check_calibration(f.calibration, limits); !e.empty())
      return "current calibration: " + e;
    const double u = f.metrics.heading_uncertainty_deg;
    if (!(u >= 0.0 && u <= OnlineCalibrator::kMaxHeadingUncertaintyDeg))
      return fmt::format(
          "current calibration: heading_uncertainty_deg {} is not a number within 0-{} deg", u,
          OnlineCalibrator::kMaxHeadingUncertaintyDeg);
    // A sphere is hard iron and field strength only: its soft iron is the identity (det 1).
    const Eigen::Matrix3d& w = f.calibration.soft_iron;
    if (f.model == Model::kSphere &&
        !((w - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() <= kSphereSoftIronTolerance))
      return "current calibration: model sphere with a soft_iron that is not the identity (a "
             "sphere fit has none; the matrix is a diag or full model's)";
  }
  if (state.next_slot != 0 && state.next_slot >= state.buffer.size()) {
    return fmt::format(
        "next_slot {} is beyond the {} samples kept (the ring's next position is within them)",
        state.next_slot, state.buffer.size());
  }
  return {};
}

}  // namespace

std::string OnlineCalibrator::setState(const State& state) {
  if (auto e = state_problem(state); !e.empty()) return e;
  const std::size_t cap = std::max<std::size_t>(params_.capacity, 1);
  buffer_ = state.buffer;
  // A smaller capacity than the saved state's keeps the newest samples.
  if (buffer_.size() > cap) buffer_.erase(buffer_.begin(), buffer_.end() - static_cast<long>(cap));
  next_slot_ = state.next_slot % cap;
  since_refit_ = state.since_refit;
  fed_ = state.fed;
  refits_ = state.refits;
  accepted_ = state.accepted;
  rejected_ = state.rejected;
  last_reason_ = state.last_reason;
  current_ = state.current;
  return {};
}

}  // namespace ecompass::calibration
