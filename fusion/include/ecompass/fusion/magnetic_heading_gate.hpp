// MagneticHeadingGate (EKF/UKF): iron that changes the field's direction but not its strength or
// dip. A truck alongside, a car park's steel or a bridge adds 5-15 uT to a 50 uT field; much of it
// can lie in the horizontal plane and turn the magnetometer's heading by 10-15 deg while |B| and
// the dip stay within MagneticDisturbanceDetector's thresholds (the simulator's car park: |B|
// -0.2 %, dip -10 deg, heading 14 deg). The gyroscope carries the heading through such a pass, so
// the gate compares the magnetometer's heading (the field rotated into the world frame with the
// filter's attitude) with the filter's: their difference, low-passed, is the innovation the
// heading update would apply. While the field is the one the filter has followed it stays within
// a few degrees (noise, the tilt error times tan(dip)). The allowance is
//   base_deg + sigmas * (heading 1-sigma grown above its settled value)
//            + drift_per_rad * (angle turned while rejecting),
// the second and third terms being what the gyroscope alone may have drifted since the field was
// last used: its random walk as the filter models it, and its scale/misalignment error, which
// grows with the angle turned (a hand-held module turning at 4 rad/s opens the gate again within
// seconds; a vehicle driving straight past iron does not). Rejection is bounded
// (max_rejection_time_s in total, recovered rejection_factor times faster while within the
// allowance): a field that stays different is the new truth, as VQF accepts a new field after a
// bounded rejection.
#pragma once

#include <Eigen/Core>

namespace ecompass::fusion {

struct MagneticHeadingGateParams {
  bool enabled = true;  // false: never reject
  // Low-pass of the heading innovation: noise, vibration and the magnetometer's latency while
  // turning (BROAD: ~10 ms, 5 deg of scatter at 5 rad/s) average out. s. Default 2 (1 s: the
  // same on the full BROAD recordings and the vehicle, but trial 10's excerpt, where the
  // sensor starts to translate, 1.47 deg instead of 1.17).
  double innovation_tau_s = 2.0;
  // Allowance for a field the filter has been following: noise left after the low-pass, and
  // what the tilt error does to the magnetometer's heading (x tan(dip)). deg. Default 2.5
  // (BROAD trial 10's maker-calibrated magnetometer differs from the converged heading by up
  // to 3-4 deg while it translates; the vehicle scenario's iron is caught from 2.5 deg on).
  double base_deg = 2.5;
  // Low-pass of the turn rate before it is integrated, so vibration is not counted as rotation.
  // s. Default 0.5.
  double rate_tau_s = 0.5;
  // What the filter's heading 1-sigma has grown by above its settled value (the gyro's drift
  // while the field was rejected), times this, is added to the allowance. Default 3.
  double sigmas = 3.0;
  // The settled heading variance follows the filter's down at once and up with this time
  // constant. s. Default 120.
  double settled_variance_tau_s = 120.0;
  // The gyro's systematic error (scale factor, axis misalignment), which carries into the
  // heading while the gyro alone carries it: this fraction of the angle turned while rejecting
  // is added to the allowance. rad/rad. Default 0.01: a calibrated MEMS gyro's 0.1-0.5 %, and
  // BROAD trial 34's 55 s of fast rotation (~60 rad) without the field drift its heading by
  // 6-7 deg, 0.11 rad.
  double drift_per_rad = 0.01;
  // Once the field is accepted again, that angle is forgotten with this time constant, about the
  // time the heading update takes to follow the magnetometer (density 0.3 against the gyro's
  // 0.005: 60 s). s. Default 60.
  double rotation_memory_s = 60.0;
  // Longest total rejection; past it the update is applied again. s. Default 60.
  double max_rejection_time_s = 60.0;
  // The budget is recovered this many times faster than it is spent. Default 2.
  double rejection_factor = 2.0;
};

struct MagneticHeadingGateResult {
  bool reject = false;          // skip the heading update (and report MAG_DISTURBED)
  double innovation_rad = 0.0;  // low-passed heading innovation
  double allowance_rad = 0.0;   // the bound it was compared with
};

class MagneticHeadingGate {
 public:
  using Params = MagneticHeadingGateParams;

  struct State {
    bool have_innovation = false, have_rate = false;
    double innovation = 0.0;                         // low-passed, rad
    Eigen::Vector3d rate = Eigen::Vector3d::Zero();  // low-passed turn rate, rad/s
    double rotation_rejected = 0.0;                  // turned while rejecting (forgetting), rad
    double rejection_time = 0.0;                     // budget spent, s
    bool have_settled = false;
    double settled_variance = 0.0;  // the filter's heading variance when settled, rad^2
  };

  explicit MagneticHeadingGate(Params params = {});

  // `innovation_rad` the magnetometer's heading minus the filter's (wrapped; NaN: no heading to
  // compare), `heading_variance` the filter's (rad^2; what it has grown by above its settled
  // value widens the allowance), `rate` the bias-corrected turn rate (rad/s; NaN without a
  // gyroscope: then the gate does nothing), dt since the previous magnetometer sample.
  MagneticHeadingGateResult update(double innovation_rad, double heading_variance,
                                   const Eigen::Vector3d& rate, double dt);

  // The field is rejected by another test (MagneticDisturbanceDetector): the gyro alone carries
  // the heading (the angle turned counts as while rejecting), and the innovation's average is
  // held, so a magnet's readings do not linger in it once the field is back.
  void hold(const Eigen::Vector3d& rate, double dt);

  const State& state() const { return state_; }
  void set_state(const State& state) { state_ = state; }
  const Params& params() const { return params_; }
  void reset() { state_ = State{}; }

 private:
  Params params_;
  State state_;
  double follow_rate(const Eigen::Vector3d& rate, double dt);  // angle turned over dt
  // The heading 1-sigma grown above the settled variance, which follows the filter's variance
  // down at once and up only slowly (settled_variance_tau_s).
  double grown_sigma(double heading_variance, double dt);

  double base_rad_ = 0.0;
};

}  // namespace ecompass::fusion
