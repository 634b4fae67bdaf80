#include "ecompass/fusion/heading_kalman_filter.hpp"

#include <algorithm>
#include <cmath>

#include "ecompass/fusion/rotation.hpp"

namespace ecompass::fusion {

HeadingKalmanFilter::HeadingKalmanFilter(Params params) : params_(params) {}

void HeadingKalmanFilter::initialize(double heading, double pitch, double roll) {
  state_.angle =
      Eigen::Vector3d(normalized_angle(kHeading, heading), pitch, normalized_angle(kRoll, roll));
  state_.rate.setZero();
  const double sa = params_.initial_angle_sigma, sr = params_.initial_rate_sigma;
  for (auto& p : state_.covariance) p = Eigen::Vector2d(sa * sa, sr * sr).asDiagonal();
  state_.initialized = true;
}

Eigen::Matrix2d HeadingKalmanFilter::transition(double dt) const {
  const double tau = params_.rate_correlation_time_s;
  const double decay = tau > 0.0 ? std::exp(-dt / tau) : 1.0;
  const double gain = tau > 0.0 ? tau * (1.0 - decay) : dt;
  Eigen::Matrix2d f;
  f << 1.0, gain, 0.0, decay;
  return f;
}

void HeadingKalmanFilter::predict(double dt) {
  if (!state_.initialized || !(dt > 0.0)) return;
  const double qa =
      params_.angular_acceleration_noise_density * params_.angular_acceleration_noise_density;
  const Eigen::Matrix2d f = transition(dt);
  const double gain = f(0, 1), decay = f(1, 1);
  Eigen::Matrix2d q;
  q << dt * dt * dt / 3.0, dt * dt / 2.0, dt * dt / 2.0, dt;
  q *= qa;
  for (int i = 0; i < 3; ++i) {
    state_.angle[i] += state_.rate[i] * gain;
    state_.rate[i] *= decay;
    state_.covariance[i] = f * state_.covariance[i] * f.transpose() + q;
  }
  for (int i = 0; i < 3; ++i)
    state_.angle[i] = normalized_angle(static_cast<Axis>(i), state_.angle[i]);
}

void HeadingKalmanFilter::update(Axis axis, double measured, double variance) {
  if (!state_.initialized || !std::isfinite(measured) || !(variance > 0.0)) return;
  const int i = axis;
  const double innovation = angle_difference(axis, measured, state_.angle[i]);
  Eigen::Matrix2d& p = state_.covariance[i];
  const double s = p(0, 0) + variance;
  const Eigen::Vector2d k = p.col(0) / s;
  state_.angle[i] += k(0) * innovation;
  state_.rate[i] += k(1) * innovation;
  p -= k * p.row(0);
  p = 0.5 * (p + p.transpose()).eval();
  state_.angle[i] = normalized_angle(axis, state_.angle[i]);
}

double HeadingKalmanFilter::normalized_angle(Axis axis, double angle) {
  switch (axis) {
    case kHeading:
      return wrap_two_pi(angle);
    case kRoll:
      return wrap_pi(angle);
    case kPitch:
      break;
  }
  // Pitch is confined to [-pi/2, pi/2]: a constant-rate overshoot is clamped, not wrapped.
  return std::clamp(angle, -0.5 * kPi, 0.5 * kPi);
}

double HeadingKalmanFilter::angle_difference(Axis axis, double a, double b) {
  return axis == kPitch ? a - b : wrap_pi(a - b);
}

double HeadingKalmanFilter::sigma(Axis axis) const {
  return std::sqrt(std::max(0.0, state_.covariance[axis](0, 0)));
}

Eigen::Quaterniond HeadingKalmanFilter::orientation() const {
  return quaternion_from_euler(roll(), pitch(), heading());
}

}  // namespace ecompass::fusion
