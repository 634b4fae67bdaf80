#include "ecompass/fusion/quaternion_ekf.hpp"

#include <cmath>

#include "ecompass/fusion/rotation.hpp"

namespace ecompass::fusion {

namespace {
Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}
}  // namespace

void QuaternionEkf::predict(const Eigen::Vector3d& gyro, double dt) {
  if (!state_.initialized || !(dt > 0.0)) return;
  const Eigen::Vector3d rate = gyro - state_.gyro_bias;
  state_.orientation = (state_.orientation * quaternion_exp(rate * dt)).normalized();
  // F = [[I, -R dt], [0, I]]: written out blockwise (P = [[A, B], [B^T, C]]).
  const Eigen::Matrix3d g = -state_.orientation.toRotationMatrix() * dt;
  Matrix6d& p = state_.covariance;
  const Eigen::Matrix3d a = p.topLeftCorner<3, 3>();
  const Eigen::Matrix3d b = p.topRightCorner<3, 3>();
  const Eigen::Matrix3d c = p.bottomRightCorner<3, 3>();
  const Eigen::Matrix3d gc = g * c;
  const Eigen::Matrix3d bg = b * g.transpose();
  Eigen::Matrix3d a_new = a + bg + bg.transpose() + gc * g.transpose();
  const Eigen::Matrix3d b_new = b + gc;
  const double rate_error = params_.gyro_relative_error * gyro.norm();
  const double qg =
      (params_.gyro_noise_density * params_.gyro_noise_density + rate_error * rate_error) * dt;
  const double qb = params_.gyro_bias_random_walk * params_.gyro_bias_random_walk * dt;
  a_new.diagonal().array() += qg;
  p.topLeftCorner<3, 3>() = a_new;
  p.topRightCorner<3, 3>() = b_new;
  p.bottomLeftCorner<3, 3>() = b_new.transpose();
  p.bottomRightCorner<3, 3>().diagonal().array() += qb;
}

void QuaternionEkf::update_accel(const Eigen::Vector3d& f, const Eigen::Matrix3d& covariance) {
  const double norm = f.norm();
  if (!state_.initialized || !(norm > 0.0) || !(covariance.diagonal().array() > 0.0).all() ||
      !std::isfinite(norm))
    return;
  const Eigen::Vector3d z = f / norm;
  const Eigen::Matrix3d rt = state_.orientation.toRotationMatrix().transpose();
  const Eigen::Vector3d up_world(0.0, 0.0, -1.0);  // direction of specific force at rest
  const Eigen::Vector3d h = rt * up_world;
  // H = [rt [up]x, 0]: only its attitude block is multiplied out.
  const Eigen::Matrix3d h_attitude = rt * skew(up_world);
  const Eigen::Matrix<double, 6, 3> pht = state_.covariance.leftCols<3>() * h_attitude.transpose();
  Eigen::Matrix3d s = h_attitude * pht.topRows<3>();
  s += covariance;
  apply_update(pht, s, z - h);
}

double QuaternionEkf::update_mag_heading(const Eigen::Vector3d& mag, double variance) {
  last_heading_update_ = {};  // no update made unless apply_heading_update runs
  if (!state_.initialized || !(variance > 0.0) || !mag.allFinite()) return 0.0;
  const Eigen::Vector3d m = state_.orientation * mag;
  const double h2 = m.x() * m.x() + m.y() * m.y();
  if (!(h2 > 1e-12 * m.squaredNorm())) return 0.0;  // field vertical: no heading information
  // H = (-mx mz / h2, -my mz / h2, 1, 0, 0, 0): only its attitude part is multiplied out.
  const Eigen::Vector3d h_attitude(-m.x() * m.z() / h2, -m.y() * m.z() / h2, 1.0);
  const double innovation = wrap_pi(-std::atan2(m.y(), m.x()));
  const Vector6d pxz = state_.covariance.leftCols<3>() * h_attitude;
  apply_heading_update(pxz, h_attitude.dot(pxz.head<3>()) + variance, innovation);
  return innovation;
}

}  // namespace ecompass::fusion
