// Low-pass of the accelerometer in a quasi-inertial frame, after VQF (D. Laidig, T. Seel,
// "VQF: Highly Accurate IMU Orientation Estimation with Bias Estimation and Magnetic Disturbance
// Rejection", Information Fusion 91, 2023, section 3.2): the idea is VQF's, the code is ours.
//
// Why: in any bounded motion the linear acceleration integrates to the velocity change, so over
// a few seconds its mean is near zero, while gravity is constant in an inertial frame. A low-pass
// in the body frame cannot use that (gravity rotates with the body, and a low-pass of it lags
// the rotation); a low-pass in a frame that does not rotate can. The frame is the body frame at
// the start, carried along by the bias-corrected gyroscope alone (strapdown integration, no
// accelerometer or magnetometer corrections, so a correction never moves the averaged history).
// Over the time constant its drift is the bias error times tau (0.01 rad/s x 3 s = 1.7 deg at
// worst, averaged to half that). The filtered specific force, rotated back into the current body
// frame, is what the orientation filters take as their tilt measurement: shaking, tapping and
// vibration average out, while the rotation is followed without lag.
//
// A second, slower low-pass in the same frame (reference_tau_s) is the gravity reference of the
// linear-acceleration gate (linear_acceleration_detector.hpp): a sustained acceleration (a
// vehicle braking or cornering for seconds) moves the fast average away from it, while the
// filter's own estimate, which follows the fast average, cannot show that. The reference is held
// while the gate rejects, so it keeps the gravity of before the acceleration.
//
// Without a gyroscope the frame cannot be carried along; then the filter passes the raw
// specific force through (and reset() restarts the average when the gyroscope comes back).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace ecompass::fusion {

struct InertialAccelLowpassParams {
  // Time constant of the first-order low-pass in the quasi-inertial frame. s. Default 3 (VQF's
  // tauAcc): long against shaking, steps and vehicle vibration (periods below 1 s), short
  // against the drift of the gyro-carried frame. 0 passes the raw specific force through.
  double tau_s = 3.0;
  // Time constant of the gravity reference. s. Default 30: ten times tau_s, so that the fast
  // average leaves it by the size of a sustained acceleration within a fraction of a second, and
  // longer than a road vehicle's manoeuvres (a 10 s corner, 10 s of accelerating), which a
  // reference of 10 s partly absorbed, releasing the gate on their tail (vehicle scenario: tilt
  // RMS 2.3 -> 1.4 deg). The gyro-carried frame's drift stays below the gate (bias error x 30 s:
  // 0.3 deg with a bias known to 0.01 deg/s, as the rest detector estimates it).
  double reference_tau_s = 30.0;
  // Split between motion the fast average removes only in part and motion it removes well: the
  // specific force minus its own low-pass with this time constant is the motion's
  // high-frequency part (above 1 / (2 pi 0.2 s) = 0.8 Hz: shaking, steps, vibration), whose
  // power, averaged over tau_s, bounds what the fast average leaves of it:
  // residual <= rms * split_tau_s / tau_s (a first-order low-pass attenuates omega > 1/split_tau_s
  // by at least split_tau_s / tau_s). s. Default 0.2.
  double split_tau_s = 0.2;
};

class InertialAccelLowpass {
 public:
  using Params = InertialAccelLowpassParams;

  struct State {
    Eigen::Quaterniond body_to_inertial = Eigen::Quaterniond::Identity();
    Eigen::Vector3d lowpass_inertial = Eigen::Vector3d::Zero();    // m/s^2, quasi-inertial frame
    Eigen::Vector3d reference_inertial = Eigen::Vector3d::Zero();  // m/s^2, slower low-pass
    Eigen::Vector3d split_inertial = Eigen::Vector3d::Zero();      // m/s^2, split_tau_s low-pass
    double high_frequency_power = 0.0;                             // (m/s^2)^2, averaged over tau_s
    bool have_accel = false;
  };

  explicit InertialAccelLowpass(Params params = {}) : params_(params) {}

  // Carries the frame along with the bias-corrected rate (rad/s, body) over dt (s).
  void rotate(const Eigen::Vector3d& rate, double dt);
  // Adds a specific-force sample (m/s^2, body) taken dt (s) after the previous one and returns
  // the low-passed specific force in the current body frame (the sample itself at first).
  // The reference follows unless `hold_reference`.
  Eigen::Vector3d update(const Eigen::Vector3d& specific_force, double dt,
                         bool hold_reference = false);
  // The low-passed specific force in the current body frame. m/s^2.
  Eigen::Vector3d body() const;
  // The fast average and the gravity reference, quasi-inertial frame. m/s^2.
  const Eigen::Vector3d& lowpass_inertial() const { return state_.lowpass_inertial; }
  const Eigen::Vector3d& reference_inertial() const { return state_.reference_inertial; }
  // Bound of what the fast average leaves of the high-frequency motion. m/s^2.
  double residual_bound() const;

  const State& state() const { return state_; }
  void set_state(const State& state) { state_ = state; }
  const Params& params() const { return params_; }
  void reset() { state_ = State{}; }

 private:
  Params params_;
  State state_;
};

}  // namespace ecompass::fusion
