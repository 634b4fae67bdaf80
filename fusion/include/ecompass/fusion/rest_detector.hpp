// Rest detection for gyroscope bias estimation, after VQF's rest detection (Laidig & Seel 2023):
// gyroscope and accelerometer readings are low-passed (filter_tau_s); the sensor is at rest when,
// for at least min_time_s, every reading stays within a threshold of its low-passed value and the
// low-passed rate is small enough to be a bias (|w_lp| < bias_limit). At rest the low-passed gyro
// reading measures the bias. Without a gyroscope only the accelerometer test applies.
// Vibration is not motion: a vehicle standing with its engine running shakes the module at
// 20-30 Hz (idle, 2nd engine order) by a few deg/s and a few tenths of m/s^2, which averages to
// nothing over the bias window. So the steadiness tests compare a short pre-filtered reading
// (vibration_tau_s) with the low-passed one, not the raw sample.
#pragma once

#include <Eigen/Core>

namespace ecompass::fusion {

struct RestDetectorParams {
  bool enabled = true;
  double filter_tau_s = 0.5;  // low-pass time constant. s. 0.5
  // Pre-filter of the readings the steadiness tests use. s. 0.05 (27 Hz idle vibration / 8.5).
  double vibration_tau_s = 0.05;
  double min_time_s = 1.5;            // steady this long before rest is declared. s. 1.5
  double gyro_threshold_dps = 2.0;    // |w - w_lp| limit. deg/s. 2
  double accel_threshold_mps2 = 0.5;  // |f - f_lp| limit. m/s^2. 0.5
  double bias_limit_dps = 2.0;        // |w_lp| above this is motion, not bias. deg/s. 2
};

class RestDetector {
 public:
  using Params = RestDetectorParams;

  struct State {
    Eigen::Vector3d gyro_lp = Eigen::Vector3d::Zero();
    Eigen::Vector3d accel_lp = Eigen::Vector3d::Zero();
    Eigen::Vector3d gyro_short = Eigen::Vector3d::Zero(), accel_short = Eigen::Vector3d::Zero();
    bool have_gyro = false, have_accel = false;
    bool gyro_steady = false, accel_steady = false;
    double gyro_steady_time = 0.0, accel_steady_time = 0.0;
  };

  explicit RestDetector(Params params = {});

  void update_gyro(const Eigen::Vector3d& rate, double dt);
  void update_accel(const Eigen::Vector3d& specific_force, double dt);
  // At rest now (needs the accelerometer; the gyro test applies once a gyro sample was seen).
  bool at_rest() const;
  // The low-passed gyro reading: the bias measurement at rest. rad/s.
  const Eigen::Vector3d& gyro_lowpass() const { return state_.gyro_lp; }

  const State& state() const { return state_; }
  void set_state(const State& state) { state_ = state; }
  const Params& params() const { return params_; }
  void reset() { state_ = State{}; }

 private:
  Params params_;
  State state_;
  double gyro_threshold_ = 0.0, bias_limit_ = 0.0;  // rad/s, derived once
};

}  // namespace ecompass::fusion
