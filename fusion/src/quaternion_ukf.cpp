#include "ecompass/fusion/quaternion_ukf.hpp"

#include <Eigen/Cholesky>
#include <cmath>

#include "ecompass/fusion/rotation.hpp"

namespace ecompass::fusion {

namespace {
constexpr double kWeight = 1.0 / 12.0;  // Wi of the 12 outer points; W0 = 0

// The offsets are +-columns of a lower-triangular Cholesky factor, so the points of its last
// three columns (and the centre) leave the attitude as it is: their attitude is the mean's, and
// what a measurement predicts for them is the centre's. Checked, not assumed, per point.
bool moves_attitude(const Eigen::Matrix<double, 6, 1>& offset) {
  return offset.head<3>().squaredNorm() != 0.0;
}
}  // namespace

bool QuaternionUkf::sigma_offsets(Eigen::Matrix<double, kN, kPoints>& offsets) const {
  const Eigen::LLT<Matrix6d> llt(static_cast<double>(kN) * state_.covariance);
  if (llt.info() != Eigen::Success) return false;
  const Matrix6d l = llt.matrixL();
  offsets.col(0).setZero();
  offsets.middleCols<kN>(1) = l;
  offsets.rightCols<kN>() = -l;
  return true;
}

void QuaternionUkf::predict(const Eigen::Vector3d& gyro, double dt) {
  if (!state_.initialized || !(dt > 0.0)) return;
  Eigen::Matrix<double, kN, kPoints> x;
  if (!sigma_offsets(x)) return;
  // Propagate every sigma point through the quaternion kinematics. The centre (weight 0) is the
  // mean itself; the points of a +-pair share exp(+-dtheta) (one is the other's conjugate).
  const Eigen::Quaterniond q_mean =
      state_.orientation * quaternion_exp((gyro - state_.gyro_bias) * dt);
  const Eigen::Quaterniond q_mean_inv = q_mean.conjugate();
  Eigen::Matrix<double, 3, kPoints> e;
  e.col(0).setZero();
  for (int j = 1; j <= kN; ++j) {
    Eigen::Quaterniond dq = Eigen::Quaterniond::Identity();
    const bool tilted = moves_attitude(x.col(j));
    if (tilted) dq = quaternion_exp(x.col(j).head<3>());
    for (int i : {j, j + kN}) {
      const Eigen::Quaterniond qi =
          tilted ? Eigen::Quaterniond(i == j ? dq : dq.conjugate()) * state_.orientation
                 : state_.orientation;
      const Eigen::Vector3d bi = state_.gyro_bias + x.col(i).tail<3>();
      const Eigen::Quaterniond qi_new = qi * quaternion_exp((gyro - bi) * dt);
      e.col(i) = quaternion_log(qi_new * q_mean_inv);
    }
  }
  const Eigen::Vector3d mean_err = e.rightCols<kPoints - 1>().rowwise().sum() * kWeight;
  state_.orientation = (quaternion_exp(mean_err) * q_mean).normalized();
  Matrix6d p = Matrix6d::Zero();
  for (int i = 1; i < kPoints; ++i) {
    Vector6d d;
    d.head<3>() = e.col(i) - mean_err;
    d.tail<3>() = x.col(i).tail<3>();  // bias is a random walk: its offsets carry over
    p.noalias() += kWeight * d * d.transpose();
  }
  const double rate_error = params_.gyro_relative_error * gyro.norm();
  const double qg =
      (params_.gyro_noise_density * params_.gyro_noise_density + rate_error * rate_error) * dt;
  const double qb = params_.gyro_bias_random_walk * params_.gyro_bias_random_walk * dt;
  p.topLeftCorner<3, 3>().diagonal().array() += qg;
  p.bottomRightCorner<3, 3>().diagonal().array() += qb;
  state_.covariance = 0.5 * (p + p.transpose());
}

void QuaternionUkf::update_accel(const Eigen::Vector3d& f, const Eigen::Matrix3d& covariance) {
  const double norm = f.norm();
  if (!state_.initialized || !(norm > 0.0) || !(covariance.diagonal().array() > 0.0).all() ||
      !std::isfinite(norm))
    return;
  Eigen::Matrix<double, kN, kPoints> x;
  if (!sigma_offsets(x)) return;
  const Eigen::Vector3d z = f / norm;
  const Eigen::Vector3d up_world(0.0, 0.0, -1.0);
  Eigen::Matrix<double, 3, kPoints> h;
  const Eigen::Vector3d h0 = state_.orientation.conjugate() * up_world;
  for (int i = 0; i < kPoints; ++i) {
    if (!moves_attitude(x.col(i))) {
      h.col(i) = h0;
      continue;
    }
    const Eigen::Quaterniond qi = quaternion_exp(x.col(i).head<3>()) * state_.orientation;
    h.col(i) = qi.conjugate() * up_world;
  }
  const Eigen::Vector3d h_mean = h.rightCols<kPoints - 1>().rowwise().sum() * kWeight;
  Eigen::Matrix3d s = Eigen::Matrix3d::Zero();
  Eigen::Matrix<double, 6, 3> pxz = Eigen::Matrix<double, 6, 3>::Zero();
  for (int i = 1; i < kPoints; ++i) {
    const Eigen::Vector3d dz = h.col(i) - h_mean;
    s.noalias() += kWeight * dz * dz.transpose();
    pxz.noalias() += kWeight * x.col(i) * dz.transpose();
  }
  s += covariance;
  apply_update(pxz, s, z - h_mean);
}

double QuaternionUkf::update_mag_heading(const Eigen::Vector3d& mag, double variance) {
  last_heading_update_ = {};  // no update made unless apply_heading_update runs
  if (!state_.initialized || !(variance > 0.0) || !mag.allFinite()) return 0.0;
  const Eigen::Vector3d m0 = state_.orientation * mag;
  if (!(m0.x() * m0.x() + m0.y() * m0.y() > 1e-12 * m0.squaredNorm())) return 0.0;
  Eigen::Matrix<double, kN, kPoints> x;
  if (!sigma_offsets(x)) return 0.0;
  // Predicted measurement: the angle of the horizontal field from north; wrapped about the
  // centre point so the statistics do not see the +-pi seam.
  const double h0 = std::atan2(m0.y(), m0.x());
  Eigen::Matrix<double, 1, kPoints> h;
  for (int i = 0; i < kPoints; ++i) {
    if (!moves_attitude(x.col(i))) {
      h(i) = h0;
      continue;
    }
    const Eigen::Quaterniond qi = quaternion_exp(x.col(i).head<3>()) * state_.orientation;
    h(i) = h0 + wrap_pi(horizontal_field_angle(qi, mag) - h0);
  }
  const double h_mean = h.tail<kPoints - 1>().sum() * kWeight;
  double s = variance;
  Vector6d pxz = Vector6d::Zero();
  for (int i = 1; i < kPoints; ++i) {
    const double dz = h(i) - h_mean;
    s += kWeight * dz * dz;
    pxz += kWeight * dz * x.col(i);
  }
  const double innovation = wrap_pi(0.0 - h_mean);
  apply_heading_update(pxz, s, innovation);
  return innovation;
}

}  // namespace ecompass::fusion
