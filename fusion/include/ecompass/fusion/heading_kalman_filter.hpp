// The method's filter: a linear Kalman filter on heading, pitch and roll, fed by the
// accelerometer/magnetometer (tilt-compensation) solution. No gyroscope.
//
// Each angle has the state (angle, rate); the rate is a first-order Gauss-Markov process (a turn
// decorrelates over rate_correlation_time_s, so without measurements the estimate stops turning
// instead of extrapolating a rate for ever) driven by white angular acceleration. The three axes
// are independent in this model, so they are three 2-state filters:
//   a = exp(-dt/tau), F = [[1, tau (1 - a)], [0, a]],  Q ~ qa^2 [[dt^3/3, dt^2/2], [dt^2/2, dt]],
//   H = [1, 0].
// Heading lives on a circle: the innovation is wrapped into (-pi, pi] and the estimate into
// [0, 2 pi), so there is no jump at 0/360. Roll (+-180) is wrapped the same way; pitch is not.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace ecompass::fusion {

struct HeadingKalmanFilterParams {
  // White angular acceleration driving the constant-rate model. rad/s^2/sqrt(Hz). Default 3:
  // hand-held rotation changes its turn rate by about 3 rad/s (170 deg/s) within a second.
  double angular_acceleration_noise_density = 3.0;
  // Correlation time of the turn rate. s. Default 1.
  double rate_correlation_time_s = 1.0;
  // Noise of the accelerometer/magnetometer solution fed to this filter, as densities
  // (variance = density^2 / update interval). rad*sqrt(s). Default 0.05 for both. In motion the
  // solution's error is dominated by linear acceleration, which tilts the accelerometer solution
  // by degrees for tenths of a second; the heading error is mostly that same tilt error seen
  // through the dip (x tan(dip)), not an independent noise. Filtering heading with the same
  // dynamics as roll and pitch keeps the three lags equal, so the output is the orientation of a
  // moment ago rather than a mix of two moments. (Previous defaults 5 rad/s^2/sqrt(Hz), 0.1 for
  // heading; with these and the KF's de-weighting of disturbed fields, BROAD trial 02 without
  // gyroscope: 5.36 -> 4.94 deg heading RMSE.)
  double tilt_noise_density = 0.05;
  double heading_noise_density = 0.05;
  // 1-sigma of the initial angles (from the first solution) and rates. rad, rad/s.
  double initial_angle_sigma = 0.1;
  double initial_rate_sigma = 1.0;
};

class HeadingKalmanFilter {
 public:
  using Params = HeadingKalmanFilterParams;
  enum Axis { kHeading = 0, kPitch = 1, kRoll = 2 };

  struct State {
    Eigen::Vector3d angle = Eigen::Vector3d::Zero();  // heading [0, 2pi), pitch, roll (rad)
    Eigen::Vector3d rate = Eigen::Vector3d::Zero();   // rad/s
    // Per-axis 2x2 covariance of (angle, rate).
    Eigen::Matrix2d covariance[3] = {Eigen::Matrix2d::Identity(), Eigen::Matrix2d::Identity(),
                                     Eigen::Matrix2d::Identity()};
    bool initialized = false;
  };

  explicit HeadingKalmanFilter(Params params = {});

  void initialize(double heading, double pitch, double roll);
  void predict(double dt);
  // The per-axis transition F of predict(dt) (the same for all three axes), for smoothing.
  Eigen::Matrix2d transition(double dt) const;
  // Measurement of one angle with `variance` (rad^2). Heading and roll innovations are wrapped.
  void update(Axis axis, double measured, double variance);

  // The filter's angle conventions, shared with the smoother: heading into [0, 2 pi), roll into
  // (-pi, pi], pitch clamped to [-pi/2, pi/2]; differences of heading and roll wrapped into
  // (-pi, pi], of pitch plain.
  static double normalized_angle(Axis axis, double angle);
  static double angle_difference(Axis axis, double a, double b);

  double heading() const { return state_.angle[kHeading]; }
  double pitch() const { return state_.angle[kPitch]; }
  double roll() const { return state_.angle[kRoll]; }
  double sigma(Axis axis) const;
  Eigen::Quaterniond orientation() const;

  const State& state() const { return state_; }
  void set_state(const State& state) { state_ = state; }
  const Params& params() const { return params_; }
  void reset() { state_ = State{}; }

 private:
  Params params_;
  State state_;
};

}  // namespace ecompass::fusion
