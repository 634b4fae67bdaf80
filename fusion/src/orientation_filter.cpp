#include "ecompass/fusion/orientation_filter.hpp"

#include <algorithm>
#include <cmath>

#include "ecompass/fusion/rotation.hpp"

namespace ecompass::fusion {

AttitudeSigma attitude_sigma(const OrientationFilterState& s) {
  const Eigen::Matrix3d p = s.covariance.topLeftCorner<3, 3>();
  const EulerAngles e = euler_from_quaternion(s.orientation);
  const Eigen::Vector3d right(-std::sin(e.heading), std::cos(e.heading), 0.0);  // Rz(psi) e_y
  const Eigen::Vector3d forward = s.orientation * Eigen::Vector3d::UnitX();
  AttitudeSigma out;
  out.heading = std::sqrt(std::max(0.0, p(2, 2)));
  out.pitch = std::sqrt(std::max(0.0, right.dot(p * right)));
  out.roll = std::sqrt(std::max(0.0, forward.dot(p * forward)));
  return out;
}

Matrix6d covariance_after_gain(const Matrix6d& p, const Vector6d& k, const Vector6d& pxz, double s) {
  Matrix6d out = p - k * pxz.transpose() - pxz * k.transpose() + (s * k) * k.transpose();
  return 0.5 * (out + out.transpose());
}

void project_gain_to_heading(Vector6d& k, const Eigen::Vector3d& down_body) {
  k(0) = 0.0;
  k(1) = 0.0;
  const Eigen::Vector3d u = down_body.normalized();
  const Eigen::Vector3d kb = k.tail<3>();
  k.tail<3>() = u * u.dot(kb);
}

}  // namespace ecompass::fusion
