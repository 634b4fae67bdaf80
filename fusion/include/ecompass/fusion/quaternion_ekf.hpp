// Multiplicative (error-state) extended Kalman filter on the orientation quaternion with the
// gyroscope bias in the state. See orientation_filter.hpp for the state and error definition.
//
//   predict:      q <- q * exp((w - b) dt);  F = [[I, -R dt], [0, I]];  Q = diag(sg^2 dt, sb^2 dt)
//   accel update: z = f/|f|, h = R^T (0, 0, -1), H = [R^T [h_n]x, 0]     (3-D, isotropic variance)
//   mag update:   z = 0, h = angle of the horizontal part of R m from north, H = dh/d(dtheta);
//                 gain projected onto heading only (project_gain_to_heading)
//   rest update:  z = low-passed gyro at rest, h = b, H = [0, I]
// Reference for the multiplicative form: F. L. Markley, "Attitude Error Representations for
// Kalman Filtering", JGCD 26(2), 2003 (here with the error in the world frame).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "ecompass/fusion/orientation_filter.hpp"

namespace ecompass::fusion {

class QuaternionEkf {
 public:
  using Params = OrientationFilterParams;
  using State = OrientationFilterState;

  explicit QuaternionEkf(Params params = {});

  // Starts from `orientation` with the initial covariance of Params (bias zero unless given).
  void initialize(const Eigen::Quaterniond& orientation,
                  const Eigen::Vector3d& gyro_bias = Eigen::Vector3d::Zero());
  // Integrates the measured rate `gyro` (rad/s, body) over dt seconds.
  void predict(const Eigen::Vector3d& gyro, double dt);
  // Grows the attitude uncertainty over dt without a rate measurement (orientation held).
  void predict_without_gyro(double dt);
  // Specific force (m/s^2, body); `variance` of the unit gravity direction per axis (rad^2).
  void update_accel(const Eigen::Vector3d& specific_force, double variance);
  // Magnetic field (any unit, body); `variance` of the heading measurement (rad^2). Corrects
  // heading (and the vertical gyro bias) only. Returns the innovation (rad).
  double update_mag_heading(const Eigen::Vector3d& mag, double variance);
  // Rest: the low-passed gyro reading measures the bias; `variance` per axis ((rad/s)^2).
  void update_rest(const Eigen::Vector3d& gyro_lowpass, double variance);

  const State& state() const { return state_; }
  void set_state(const State& state) { state_ = state; }
  const Params& params() const { return params_; }
  void reset() { state_ = State{}; }

 private:
  void inject(const Vector6d& dx);

  Params params_;
  State state_;
};

}  // namespace ecompass::fusion
