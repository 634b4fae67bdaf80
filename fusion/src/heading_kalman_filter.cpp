#include "ecompass/fusion/heading_kalman_filter.hpp"

#include <algorithm>
#include <cmath>

#include "ecompass/fusion/rotation.hpp"

namespace ecompass::fusion {

HeadingKalmanFilter::HeadingKalmanFilter(Params params) : params_(params) {}

void HeadingKalmanFilter::initialize(double heading, double pitch, double roll) {
  state_.angle = Eigen::Vector3d(wrap_two_pi(heading), pitch, wrap_pi(roll));
  state_.rate.setZero();
  const double sa = params_.initial_angle_sigma, sr = params_.initial_rate_sigma;
  for (auto& p : state_.covariance) p = Eigen::Vector2d(sa * sa, sr * sr).asDiagonal();
  state_.initialized = true;
}

void HeadingKalmanFilter::predict(double dt) {
  if (!state_.initialized || !(dt > 0.0)) return;
  const double qa = params_.angular_acceleration_noise_density * params_.angular_acceleration_noise_density;
  const double tau = params_.rate_correlation_time_s;
  const double decay = tau > 0.0 ? std::exp(-dt / tau) : 1.0;
  const double gain = tau > 0.0 ? tau * (1.0 - decay) : dt;
  Eigen::Matrix2d f;
  f << 1.0, gain, 0.0, decay;
  Eigen::Matrix2d q;
  q << dt * dt * dt / 3.0, dt * dt / 2.0, dt * dt / 2.0, dt;
  q *= qa;
  for (int i = 0; i < 3; ++i) {
    state_.angle[i] += state_.rate[i] * gain;
    state_.rate[i] *= decay;
    state_.covariance[i] = f * state_.covariance[i] * f.transpose() + q;
  }
  state_.angle[kHeading] = wrap_two_pi(state_.angle[kHeading]);
  state_.angle[kRoll] = wrap_pi(state_.angle[kRoll]);
  // Pitch is confined to [-pi/2, pi/2]: a constant-rate overshoot is clamped, not wrapped.
  state_.angle[kPitch] = std::clamp(state_.angle[kPitch], -0.5 * kPi, 0.5 * kPi);
}

void HeadingKalmanFilter::update(Axis axis, double measured, double variance) {
  if (!state_.initialized || !std::isfinite(measured) || !(variance > 0.0)) return;
  const int i = axis;
  double innovation = measured - state_.angle[i];
  if (axis != kPitch) innovation = wrap_pi(innovation);
  Eigen::Matrix2d& p = state_.covariance[i];
  const double s = p(0, 0) + variance;
  const Eigen::Vector2d k = p.col(0) / s;
  state_.angle[i] += k(0) * innovation;
  state_.rate[i] += k(1) * innovation;
  p -= k * p.row(0);
  p = 0.5 * (p + p.transpose()).eval();
  if (axis == kHeading) state_.angle[i] = wrap_two_pi(state_.angle[i]);
  if (axis == kRoll) state_.angle[i] = wrap_pi(state_.angle[i]);
  if (axis == kPitch) state_.angle[i] = std::clamp(state_.angle[i], -0.5 * kPi, 0.5 * kPi);
}

double HeadingKalmanFilter::sigma(Axis axis) const {
  return std::sqrt(std::max(0.0, state_.covariance[axis](0, 0)));
}

Eigen::Quaterniond HeadingKalmanFilter::orientation() const {
  return quaternion_from_euler(roll(), pitch(), heading());
}

}  // namespace ecompass::fusion
