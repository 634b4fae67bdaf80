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

Matrix6d covariance_after_gain(const Matrix6d& p, const Vector6d& k, const Vector6d& pxz,
                               double s) {
  Matrix6d out = p - k * pxz.transpose() - pxz * k.transpose() + (s * k) * k.transpose();
  return 0.5 * (out + out.transpose());
}

void OrientationFilter::initialize(const Eigen::Quaterniond& orientation,
                                   const Eigen::Vector3d& gyro_bias) {
  state_.orientation = orientation.normalized();
  state_.gyro_bias = gyro_bias;
  state_.covariance.setZero();
  const double st = params_.initial_tilt_sigma, sh = params_.initial_heading_sigma;
  const double sb = params_.initial_bias_sigma;
  state_.covariance.diagonal() << st * st, st * st, sh * sh, sb * sb, sb * sb, sb * sb;
  state_.initialized = true;
}

void OrientationFilter::predict_without_gyro(double dt) {
  if (!state_.initialized || !(dt > 0.0)) return;
  const double q = params_.no_gyro_rate_noise_density * params_.no_gyro_rate_noise_density * dt;
  state_.covariance.topLeftCorner<3, 3>().diagonal().array() += q;
}

void OrientationFilter::update_rest(const Eigen::Vector3d& gyro_lowpass, double variance,
                                    bool bias_only) {
  if (!state_.initialized || !(variance > 0.0) || !gyro_lowpass.allFinite()) return;
  const Eigen::Matrix<double, 6, 3> pht = state_.covariance.rightCols<3>();
  Eigen::Matrix3d s = state_.covariance.bottomRightCorner<3, 3>();
  s.diagonal().array() += variance;
  Eigen::Matrix<double, 6, 3> k = pht * s.inverse();
  if (bias_only) k.topRows<3>().setZero();
  // Joseph form, which holds for a gain that is not the optimal one.
  const Matrix6d p =
      state_.covariance - k * pht.transpose() - pht * k.transpose() + k * s * k.transpose();
  state_.covariance = 0.5 * (p + p.transpose());
  inject(k * (gyro_lowpass - state_.gyro_bias));
}

void OrientationFilter::apply_update(const Eigen::Matrix<double, 6, 3>& pxz,
                                     const Eigen::Matrix3d& s, const Eigen::Vector3d& innovation) {
  const Eigen::Matrix<double, 6, 3> k = pxz * s.inverse();
  const Matrix6d p = state_.covariance - k * pxz.transpose();
  state_.covariance = 0.5 * (p + p.transpose());
  inject(k * innovation);
}

void OrientationFilter::apply_heading_update(const Vector6d& pxz, double s, double innovation) {
  Vector6d k = pxz / s;
  project_gain_to_heading(k, state_.orientation.conjugate() * Eigen::Vector3d::UnitZ());
  last_heading_update_ = {innovation, s, k(2)};
  state_.covariance = covariance_after_gain(state_.covariance, k, pxz, s);
  inject(k * innovation);
}

void OrientationFilter::rotate_heading(double angle) {
  if (!state_.initialized || angle == 0.0 || !std::isfinite(angle)) return;
  state_.orientation =
      (quaternion_exp(Eigen::Vector3d(0.0, 0.0, angle)) * state_.orientation).normalized();
}

void OrientationFilter::inject(const Vector6d& dx) {
  state_.orientation = (quaternion_exp(dx.head<3>()) * state_.orientation).normalized();
  state_.gyro_bias += dx.tail<3>();
  const double n = state_.gyro_bias.norm();
  if (n > params_.max_bias) state_.gyro_bias *= params_.max_bias / n;
}

void project_gain_to_heading(Vector6d& k, const Eigen::Vector3d& down_body) {
  k(0) = 0.0;
  k(1) = 0.0;
  const Eigen::Vector3d u = down_body.normalized();
  const Eigen::Vector3d kb = k.tail<3>();
  k.tail<3>() = u * u.dot(kb);
}

}  // namespace ecompass::fusion
