#include "ecompass/fusion/magnetic_disturbance_detector.hpp"

#include <algorithm>
#include <cmath>

#include "ecompass/fusion/lowpass.hpp"
#include "ecompass/fusion/rotation.hpp"

namespace ecompass::fusion {

MagneticDisturbanceDetector::MagneticDisturbanceDetector(Params params)
    : params_(params),
      dip_threshold_rad_(params.dip_threshold_deg * kDegToRad),
      min_gyro_radps_(params.new_reference_min_gyro_dps * kDegToRad) {}

void MagneticDisturbanceDetector::set_reference(double norm, double dip_rad) {
  if (norm > 0.0 && std::isfinite(norm)) {
    state_.reference_norm = norm;
    state_.have_reference_norm = true;
  }
  if (std::isfinite(dip_rad)) {
    state_.reference_dip = dip_rad;
    state_.have_reference_dip = true;
  }
}

bool MagneticDisturbanceDetector::deviates(double norm, double dip, double ref_norm,
                                           double ref_dip) const {
  return std::abs(norm - ref_norm) > params_.norm_threshold * ref_norm ||
         std::abs(dip - ref_dip) > dip_threshold_rad_;
}

void MagneticDisturbanceDetector::track_current(double norm, double dip, double dt) {
  State& s = state_;
  if (!s.have_current) {
    s.current_norm = norm;
    s.current_dip = dip;
    s.have_current = true;
  } else {
    const double a = lowpass_gain(dt, params_.current_tau_s);
    s.current_norm += a * (norm - s.current_norm);
    s.current_dip += a * (dip - s.current_dip);
  }
  s.elapsed += dt;
  if (!params_.enabled) return;
  if (!s.have_reference_norm) {
    s.reference_norm = s.current_norm;
    s.have_reference_norm = true;
  }
  if (!s.have_reference_dip) {
    s.reference_dip = s.current_dip;
    s.have_reference_dip = true;
  }
}

// The field agrees with the reference: after min_undisturbed_time_s of agreement the reference
// follows it slowly and the rejection time already spent is paid back.
void MagneticDisturbanceDetector::follow_reference(double dt) {
  State& s = state_;
  s.undisturbed_time += dt;
  s.have_candidate = false;
  if (!s.disturbed || s.undisturbed_time >= params_.min_undisturbed_time_s) {
    s.disturbed = false;
    const double a = lowpass_gain(dt, params_.reference_tau_s);
    s.reference_norm += a * (s.current_norm - s.reference_norm);
    s.reference_dip += a * (s.current_dip - s.reference_dip);
    s.rejection_time = std::max(0.0, s.rejection_time - params_.rejection_factor * dt);
  }
}

// The field disagrees: a field that stays constant while the sensor turns (gyro above
// new_reference_min_gyro_dps) for new_reference_time_s becomes the new reference.
void MagneticDisturbanceDetector::track_candidate(double dt, double gyro_norm) {
  State& s = state_;
  s.disturbed = true;
  s.undisturbed_time = 0.0;
  if (!s.have_candidate ||
      deviates(s.current_norm, s.current_dip, s.candidate_norm, s.candidate_dip)) {
    s.candidate_norm = s.current_norm;
    s.candidate_dip = s.current_dip;
    s.candidate_time = 0.0;
    s.have_candidate = true;
  } else {
    const double a = lowpass_gain(dt, params_.current_tau_s * 10.0);
    s.candidate_norm += a * (s.current_norm - s.candidate_norm);
    s.candidate_dip += a * (s.current_dip - s.candidate_dip);
    if (!std::isfinite(gyro_norm) || gyro_norm >= min_gyro_radps_) s.candidate_time += dt;
  }
  const double needed = s.elapsed < params_.new_reference_time_s
                            ? params_.new_reference_first_time_s
                            : params_.new_reference_time_s;
  if (s.candidate_time >= needed) {
    s.reference_norm = s.candidate_norm;
    s.reference_dip = s.candidate_dip;
    s.have_candidate = false;
    s.disturbed = false;
    s.rejection_time = 0.0;
    s.undisturbed_time = 0.0;
  }
}

MagneticDisturbanceResult MagneticDisturbanceDetector::verdict(double norm, double dip,
                                                               double dt) const {
  const State& s = state_;
  MagneticDisturbanceResult r;
  r.norm = s.current_norm;
  r.dip_rad = s.current_dip;
  // A single sample far off is rejected too, before the low-passed values catch up: the onset
  // of a disturbance must not reach the filter.
  if (!s.disturbed && deviates(norm, dip, s.reference_norm, s.reference_dip) &&
      s.rejection_time <= params_.max_rejection_time_s) {
    r.disturbed = true;
    r.reject = true;
    return r;
  }
  if (s.disturbed) {
    r.disturbed = true;
    if (s.rejection_time + dt <= params_.max_rejection_time_s) {
      r.reject = true;
    } else {
      r.variance_scale = params_.rejection_factor * params_.rejection_factor;
    }
  }
  return r;
}

MagneticDisturbanceResult MagneticDisturbanceDetector::update(const Eigen::Vector3d& mag,
                                                              const Eigen::Vector3d& down_body,
                                                              double dt, double gyro_norm) {
  const double norm = mag.norm();
  if (!(norm > 0.0) || !std::isfinite(norm)) {
    MagneticDisturbanceResult r;
    r.reject = true;
    return r;
  }
  dt = std::max(0.0, dt);
  const double down_norm = down_body.norm();
  const double dip = down_norm > 0.0
                         ? std::asin(std::clamp(mag.dot(down_body) / (norm * down_norm), -1.0, 1.0))
                         : 0.0;
  track_current(norm, dip, dt);
  if (!params_.enabled) {
    MagneticDisturbanceResult r;
    r.norm = state_.current_norm;
    r.dip_rad = state_.current_dip;
    return r;
  }
  if (!deviates(state_.current_norm, state_.current_dip, state_.reference_norm,
                state_.reference_dip))
    follow_reference(dt);
  else
    track_candidate(dt, gyro_norm);
  const MagneticDisturbanceResult r = verdict(norm, dip, dt);
  // Time spent disturbed counts toward max_rejection_time_s (not for a lone outlier).
  if (state_.disturbed) state_.rejection_time += dt;
  return r;
}

}  // namespace ecompass::fusion
