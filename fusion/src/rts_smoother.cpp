#include "ecompass/fusion/rts_smoother.hpp"

#include <Eigen/Cholesky>
#include <utility>

namespace ecompass::fusion {

void HeadingRtsSmoother::add_prediction(const State& filtered, double dt) {
  filtered_.push_back(filtered);
  dt_.push_back(dt);
}

void HeadingRtsSmoother::clear() {
  filtered_.clear();
  dt_.clear();
}

void HeadingRtsSmoother::reserve(std::size_t predictions) {
  filtered_.reserve(predictions + 1);
  dt_.reserve(predictions);
}

std::vector<HeadingRtsSmoother::State> HeadingRtsSmoother::take_smoothed(
    const State& final_filtered) {
  std::vector<State> states = std::move(filtered_);
  const std::vector<double> dts = std::move(dt_);
  clear();
  if (!final_filtered.initialized) return {};
  states.push_back(final_filtered);
  // Backward: states[k + 1] is already smoothed, states[k] still filtered.
  for (std::size_t k = dts.size(); k-- > 0;) {
    State& out = states[k];
    const State& next = states[k + 1];
    if (!out.initialized) continue;
    const State filtered = out;
    filter_.set_state(filtered);
    filter_.predict(dts[k]);
    const State& predicted = filter_.state();
    const Eigen::Matrix2d transition = filter_.transition(dts[k]);
    for (int i = 0; i < 3; ++i) {
      const auto axis = static_cast<HeadingKalmanFilter::Axis>(i);
      const Eigen::Matrix2d& p_filtered = filtered.covariance[i];
      const Eigen::Matrix2d& p_predicted = predicted.covariance[i];
      // C = P_f F^T P_p^-1, computed as C^T = P_p^-1 (F P_f) (both covariances symmetric).
      const Eigen::Matrix2d gain = p_predicted.ldlt().solve(transition * p_filtered).transpose();
      const Eigen::Vector2d correction(
          HeadingKalmanFilter::angle_difference(axis, next.angle[i], predicted.angle[i]),
          next.rate[i] - predicted.rate[i]);
      const Eigen::Vector2d delta = gain * correction;
      out.angle[i] = HeadingKalmanFilter::normalized_angle(axis, filtered.angle[i] + delta(0));
      out.rate[i] = filtered.rate[i] + delta(1);
      const Eigen::Matrix2d p =
          p_filtered + gain * (next.covariance[i] - p_predicted) * gain.transpose();
      out.covariance[i] = 0.5 * (p + p.transpose());
    }
  }
  return states;
}

}  // namespace ecompass::fusion
