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

class QuaternionEkf : public OrientationFilter {
 public:
  explicit QuaternionEkf(Params params = {}) : OrientationFilter(params) {}

  // Integrates the measured rate `gyro` (rad/s, body) over dt seconds.
  void predict(const Eigen::Vector3d& gyro, double dt);
  // Specific force (m/s^2, body); `variance` of the unit gravity direction per axis (rad^2).
  void update_accel(const Eigen::Vector3d& specific_force, double variance) {
    update_accel(specific_force, Eigen::Matrix3d(variance * Eigen::Matrix3d::Identity()));
  }
  // The same with the measured direction's covariance (body frame, symmetric positive definite):
  // a huge variance along a direction means the measurement tells nothing along it.
  void update_accel(const Eigen::Vector3d& specific_force, const Eigen::Matrix3d& covariance);
  // Magnetic field (any unit, body); `variance` of the heading measurement (rad^2). Corrects
  // heading (and the vertical gyro bias) only. Returns the innovation (rad).
  double update_mag_heading(const Eigen::Vector3d& mag, double variance);
  // initialize, predict_without_gyro, update_rest, state access: OrientationFilter.
};

}  // namespace ecompass::fusion
