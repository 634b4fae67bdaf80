// Unscented Kalman filter on the orientation quaternion with the gyroscope bias in the state, in
// the error-state form (USQUE-like: sigma points are drawn on the 6-D error (dtheta, db) around
// the estimate and mapped through the quaternion, so the quaternion stays unit). Same state,
// error definition and update interface as QuaternionEkf (see orientation_filter.hpp).
// Reference: J. L. Crassidis, F. L. Markley, "Unscented Filtering for Spacecraft Attitude
// Estimation", JGCD 26(4), 2003.
//
// Sigma points: 2n + 1 with n = 6, scaled transform with alpha = 1, beta = 0, kappa = 0
// (W0 = 0, Wi = 1/12, spread sqrt(6 P)). The magnetometer update uses the sigma points for the
// innovation statistics and then projects the gain onto heading, as the EKF does.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>

#include "ecompass/fusion/orientation_filter.hpp"

namespace ecompass::fusion {

class QuaternionUkf : public OrientationFilter {
 public:
  explicit QuaternionUkf(Params params = {}) : OrientationFilter(params) {}

  void predict(const Eigen::Vector3d& gyro, double dt);
  void update_accel(const Eigen::Vector3d& specific_force, double variance) {
    update_accel(specific_force, Eigen::Matrix3d(variance * Eigen::Matrix3d::Identity()));
  }
  // The same with the measured direction's covariance (body frame, symmetric positive definite):
  // a huge variance along a direction means the measurement tells nothing along it.
  void update_accel(const Eigen::Vector3d& specific_force, const Eigen::Matrix3d& covariance);
  double update_mag_heading(const Eigen::Vector3d& mag, double variance);
  // initialize, predict_without_gyro, update_rest, state access: OrientationFilter.

 private:
  static constexpr int kN = 6;
  static constexpr int kPoints = 2 * kN + 1;
  // Error-state offsets of the sigma points (column 0 is the centre), or false if P is not
  // positive definite (then the update is skipped).
  bool sigma_offsets(Eigen::Matrix<double, kN, kPoints>& offsets) const;
};

}  // namespace ecompass::fusion
