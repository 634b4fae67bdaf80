// GyroScaleEstimator: the gyroscope's scale-factor error on each body axis, learned from the
// heading the magnetometer gives after the sensor has turned (fusion/README.md, session 15).
//
// A scale error s (the measured rate is (1 + s) times the true one, per axis) makes the
// integrated heading drift by s times the angle turned about the vertical: on BROAD trial 28,
// 23 turns one way drift the gyro-only heading by 8 deg. The estimator runs beside the
// orientation filter, as the bias part of a two-stage (Friedland) filter: the filter keeps its
// six states, and this keeps the three scale states with
//   J      sensitivity of the filter's heading error to the remaining scale error (1x3, rad),
//          grown while turning (dJ/dt = -(u o w)^T, u the body's down direction, w the rate)
//          and shrunk by each heading update's gain (J <- (1 - k) J);
//   update the filter's heading innovation nu measures J ds with the innovation's variance:
//          ds += K nu, and the heading is moved by the part of the error now explained.
// The rate given to the filter is then the measured one divided by 1 + s.
#pragma once

#include <Eigen/Core>

#include "ecompass/fusion/orientation_filter.hpp"

namespace ecompass::fusion {

struct GyroScaleEstimatorParams {
  // 1-sigma of each axis' initial scale error. 1 (0.01 = 1 %). Default 0: the estimator is off
  // and the rate goes to the filter as measured.
  double initial_sigma = 0.01;
  // Random walk of the scale error. 1/sqrt(s). Default 1e-5 (0.06 % an hour).
  double random_walk = 1e-5;
  // Limit of each axis' estimate. 1. Default 0.05 (5 %).
  double max_scale = 0.05;
  // The scale learns only from heading updates made while turning slower than this: in fast
  // motion the field's heading carries errors that follow the motion (BROAD: -1.3 to -3.4 deg
  // on the undisturbed recordings, -7.9 deg near trial 30's magnet), which the scale would
  // otherwise learn as its own. rad/s. Default 1.
  double update_max_rate_radps = 1.0;
};

struct GyroScaleEstimatorState {
  Eigen::Vector3d scale = Eigen::Vector3d::Zero();              // s per body axis
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();         // of s
  Eigen::RowVector3d sensitivity = Eigen::RowVector3d::Zero();  // J, rad per unit s
};

class GyroScaleEstimator {
 public:
  using Params = GyroScaleEstimatorParams;
  using State = GyroScaleEstimatorState;

  explicit GyroScaleEstimator(Params params = {});

  bool enabled() const { return params_.initial_sigma > 0.0; }
  // The bias-free rate (rad/s, body) with the estimated scale removed.
  Eigen::Vector3d correct(const Eigen::Vector3d& rate) const {
    return rate.cwiseQuotient((Eigen::Vector3d::Ones() + state_.scale));
  }
  // The filter integrated the corrected `rate` over dt with the body's down direction `down`.
  void propagate(const Eigen::Vector3d& rate, const Eigen::Vector3d& down, double dt);
  // After the filter's heading update `u`, made turning at `turn_rate` (rad/s; NaN: unknown):
  // updates the scale and returns the heading correction (rad, about the world's down axis) for
  // the filter. Faster than update_max_rate_radps only the sensitivity follows the update.
  double update(const HeadingUpdateResult& u, double turn_rate);

  const State& state() const { return state_; }
  void set_state(const State& state) { state_ = state; }
  void reset();

 private:
  Params params_;
  State state_;
};

}  // namespace ecompass::fusion
