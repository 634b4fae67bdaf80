#include "ecompass/fusion/magnetic_heading_gate.hpp"

#include <algorithm>
#include <cmath>

#include "ecompass/fusion/lowpass.hpp"
#include "ecompass/fusion/rotation.hpp"

namespace ecompass::fusion {

MagneticHeadingGate::MagneticHeadingGate(Params params)
    : params_(params), base_rad_(params.base_deg * kDegToRad) {}

double MagneticHeadingGate::follow_rate(const Eigen::Vector3d& rate, double dt) {
  State& s = state_;
  if (!s.have_rate) {
    s.rate = rate;
    s.have_rate = true;
  } else {
    s.rate += lowpass_gain(dt, params_.rate_tau_s) * (rate - s.rate);
  }
  return dt * s.rate.norm();
}

double MagneticHeadingGate::grown_sigma(double heading_variance, double dt) {
  State& s = state_;
  const double var = std::max(0.0, heading_variance);
  if (!s.have_settled || !(var >= s.settled_variance)) {
    s.settled_variance = var;
    s.have_settled = true;
  } else {
    s.settled_variance +=
        lowpass_gain(dt, params_.settled_variance_tau_s) * (var - s.settled_variance);
  }
  return std::sqrt(std::max(0.0, var - s.settled_variance));
}

void MagneticHeadingGate::hold(const Eigen::Vector3d& rate, double dt) {
  if (!params_.enabled || !rate.allFinite()) return;
  state_.rotation_rejected += follow_rate(rate, std::max(0.0, dt));
}

MagneticHeadingGateResult MagneticHeadingGate::update(double innovation_rad,
                                                      double heading_variance,
                                                      const Eigen::Vector3d& rate, double dt) {
  MagneticHeadingGateResult r;
  if (!params_.enabled) return r;
  dt = std::max(0.0, dt);
  // Tracked on every sample with a variance, so the settled value is there when a heading is.
  const double heading_sigma_rad = grown_sigma(heading_variance, dt);
  if (!rate.allFinite() || !std::isfinite(innovation_rad)) return r;
  State& s = state_;
  const double turned = follow_rate(rate, dt);
  if (!s.have_innovation) {
    s.innovation = innovation_rad;
    s.have_innovation = true;
  } else {
    // The innovation is an angle: low-pass its wrapped change, so a step across +-180 deg does
    // not average to zero.
    s.innovation = wrap_pi(s.innovation + lowpass_gain(dt, params_.innovation_tau_s) *
                                              wrap_pi(innovation_rad - s.innovation));
  }
  const double forget = lowpass_gain(dt, params_.rotation_memory_s);
  r.innovation_rad = s.innovation;
  r.allowance_rad =
      base_rad_ + params_.sigmas * heading_sigma_rad + params_.drift_per_rad * s.rotation_rejected;
  const bool outside = std::abs(s.innovation) > r.allowance_rad;
  if (!outside) {
    s.rejection_time = std::max(0.0, s.rejection_time - params_.rejection_factor * dt);
    s.rotation_rejected -= forget * s.rotation_rejected;
    return r;
  }
  s.rejection_time += dt;
  s.rotation_rejected += turned;
  r.reject = s.rejection_time <= params_.max_rejection_time_s;
  return r;
}

}  // namespace ecompass::fusion
