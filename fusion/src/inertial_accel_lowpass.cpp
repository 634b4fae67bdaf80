#include "ecompass/fusion/inertial_accel_lowpass.hpp"

#include <algorithm>
#include <cmath>

#include "ecompass/fusion/lowpass.hpp"
#include "ecompass/fusion/rotation.hpp"

namespace ecompass::fusion {

void InertialAccelLowpass::rotate(const Eigen::Vector3d& rate, double dt) {
  if (!(dt > 0.0) || !rate.allFinite()) return;
  state_.body_to_inertial = (state_.body_to_inertial * quaternion_exp(rate * dt)).normalized();
}

Eigen::Vector3d InertialAccelLowpass::update(const Eigen::Vector3d& f, double dt,
                                             bool hold_reference) {
  const Eigen::Vector3d f_inertial = state_.body_to_inertial * f;
  if (!state_.have_accel) {
    state_.lowpass_inertial = state_.reference_inertial = state_.split_inertial = f_inertial;
    state_.have_accel = true;
    return body();
  }
  dt = std::max(0.0, dt);
  const double a = lowpass_gain(dt, params_.tau_s);
  state_.lowpass_inertial += a * (f_inertial - state_.lowpass_inertial);
  state_.split_inertial +=
      lowpass_gain(dt, params_.split_tau_s) * (f_inertial - state_.split_inertial);
  state_.high_frequency_power +=
      a * ((f_inertial - state_.split_inertial).squaredNorm() - state_.high_frequency_power);
  if (!hold_reference)
    state_.reference_inertial +=
        lowpass_gain(dt, params_.reference_tau_s) * (f_inertial - state_.reference_inertial);
  return body();
}

double InertialAccelLowpass::residual_bound() const {
  return params_.tau_s > 0.0
             ? std::sqrt(state_.high_frequency_power) * params_.split_tau_s / params_.tau_s
             : 0.0;
}

Eigen::Vector3d InertialAccelLowpass::body() const {
  return state_.body_to_inertial.conjugate() * state_.lowpass_inertial;
}

}  // namespace ecompass::fusion
