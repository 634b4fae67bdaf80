#include "ecompass/fusion/rest_detector.hpp"

#include <cmath>

#include "ecompass/fusion/lowpass.hpp"
#include "ecompass/fusion/rotation.hpp"

namespace ecompass::fusion {

RestDetector::RestDetector(Params params)
    : params_(params),
      gyro_threshold_(params.gyro_threshold_dps * kDegToRad),
      bias_limit_(params.bias_limit_dps * kDegToRad) {}

void RestDetector::update_gyro(const Eigen::Vector3d& w, double dt) {
  State& s = state_;
  if (!w.allFinite()) return;
  if (!s.have_gyro) {
    s.gyro_lp = s.gyro_short = w;
    s.have_gyro = true;
    return;
  }
  s.gyro_lp += lowpass_gain(dt, params_.filter_tau_s) * (w - s.gyro_lp);
  s.gyro_short += lowpass_gain(dt, params_.vibration_tau_s) * (w - s.gyro_short);
  const bool steady =
      (s.gyro_short - s.gyro_lp).norm() < gyro_threshold_ && s.gyro_lp.norm() < bias_limit_;
  s.gyro_steady_time = steady ? s.gyro_steady_time + dt : 0.0;
  s.gyro_steady = s.gyro_steady_time >= params_.min_time_s;
}

void RestDetector::update_accel(const Eigen::Vector3d& f, double dt) {
  State& s = state_;
  if (!f.allFinite()) return;
  if (!s.have_accel) {
    s.accel_lp = s.accel_short = f;
    s.have_accel = true;
    return;
  }
  s.accel_lp += lowpass_gain(dt, params_.filter_tau_s) * (f - s.accel_lp);
  s.accel_short += lowpass_gain(dt, params_.vibration_tau_s) * (f - s.accel_short);
  const bool steady = (s.accel_short - s.accel_lp).norm() < params_.accel_threshold_mps2;
  s.accel_steady_time = steady ? s.accel_steady_time + dt : 0.0;
  s.accel_steady = s.accel_steady_time >= params_.min_time_s;
}

bool RestDetector::at_rest() const {
  if (!params_.enabled || !state_.have_accel) return false;
  return state_.accel_steady && (!state_.have_gyro || state_.gyro_steady);
}

}  // namespace ecompass::fusion
