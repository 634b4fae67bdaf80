#include "ecompass/fusion/gyro_scale_estimator.hpp"

#include <algorithm>
#include <cmath>

namespace ecompass::fusion {

GyroScaleEstimator::GyroScaleEstimator(Params params) : params_(params) {
  reset();
}

void GyroScaleEstimator::reset() {
  state_ = State{};
  state_.covariance.diagonal().setConstant(params_.initial_sigma * params_.initial_sigma);
}

void GyroScaleEstimator::propagate(const Eigen::Vector3d& rate, const Eigen::Vector3d& down,
                                   double dt) {
  if (!enabled() || !(dt > 0.0)) return;
  state_.sensitivity -= dt * down.cwiseProduct(rate).transpose();
  state_.covariance.diagonal().array() += params_.random_walk * params_.random_walk * dt;
}

double GyroScaleEstimator::update(const HeadingUpdateResult& u, double turn_rate) {
  if (!enabled() || !(u.innovation_variance > 0.0)) return 0.0;
  if (!(turn_rate <= params_.update_max_rate_radps)) {
    state_.sensitivity *= 1.0 - u.heading_gain;
    return 0.0;
  }
  const Eigen::RowVector3d j = state_.sensitivity;
  const Eigen::Vector3d pjt = state_.covariance * j.transpose();
  const double s = j.dot(pjt) + u.innovation_variance;
  const Eigen::Vector3d delta_wanted = pjt * (u.innovation / s);
  const Eigen::Vector3d before = state_.scale;
  state_.scale =
      (state_.scale + delta_wanted).cwiseMax(-params_.max_scale).cwiseMin(params_.max_scale);
  const Eigen::Matrix3d p = state_.covariance - pjt * pjt.transpose() / s;
  state_.covariance = 0.5 * (p + p.transpose());
  state_.sensitivity = (1.0 - u.heading_gain) * j;
  return state_.sensitivity.dot(state_.scale - before);
}

}  // namespace ecompass::fusion
