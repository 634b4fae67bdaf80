#include "ecompass/fusion/linear_acceleration_detector.hpp"

#include <algorithm>
#include <cmath>

#include "ecompass/fusion/rotation.hpp"

namespace ecompass::fusion {

LinearAccelerationResult detect_linear_acceleration(const Eigen::Vector3d& f,
                                                    const LinearAccelerationParams& params) {
  LinearAccelerationResult r;
  const double excess = std::abs(f.norm() - params.gravity_mps2);
  if (!std::isfinite(excess)) {
    r.disturbed = true;
    r.added_variance = 1e6;
    return r;
  }
  r.disturbed = excess > params.tolerance_mps2;
  const double angle = excess / params.gravity_mps2;
  r.added_variance = params.weight * angle * angle;
  return r;
}

LinearAccelerationGate::LinearAccelerationGate(Params params)
    : params_(params),
      min_angle_rad_(params.rejection_angle_deg * kDegToRad),
      release_angle_rad_(params.release_angle_deg * kDegToRad) {}

LinearAccelerationGateResult LinearAccelerationGate::update(double angle_rad, double residual,
                                                            double dt) {
  LinearAccelerationGateResult r;
  r.angle_rad = angle_rad;
  dt = std::max(0.0, dt);
  const double widening = params_.residual_sigmas * std::max(0.0, residual) / params_.gravity_mps2;
  state_.disturbed =
      r.angle_rad > (state_.disturbed ? release_angle_rad_ : min_angle_rad_) + widening;
  if (!state_.disturbed) {
    state_.rejection_time = std::max(0.0, state_.rejection_time - params_.rejection_factor * dt);
    return r;
  }
  r.disturbed = true;
  if (state_.rejection_time < params_.max_rejection_time_s) {
    state_.rejection_time += dt;
    r.reject = true;
  }
  return r;
}

}  // namespace ecompass::fusion
