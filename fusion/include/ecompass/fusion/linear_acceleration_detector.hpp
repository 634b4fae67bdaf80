// Linear acceleration, two ways.
//
// detect_linear_acceleration (the KF, which has no gyroscope): from the specific-force norm against
// gravity (as MATLAB ahrsfilter and x-io Fusion's acceleration rejection): the accelerometer
// measures gravity only when the sensor does not accelerate, so a norm far from g means the
// direction is not "down" either.
//
// De-weighting: a linear acceleration a tilts the measured direction by up to |a|/g rad, and
// | |f| - g | is a lower bound of |a|. The tilt update's variance therefore gets the additive
// term weight * (| |f| - g | / g)^2 (rad^2) on top of the noise-density variance. This is the
// known size of the error, not a switch: a vibration that averages out still contributes, while
// a large acceleration is down-weighted in proportion. The sample is flagged (ACCEL_DISTURBED)
// when | |f| - g | exceeds the tolerance.
//
// LinearAccelerationGate (EKF/UKF): the tilt measurement is the specific force low-passed in a
// quasi-inertial frame (inertial_accel_lowpass.hpp), in which bounded motion averages out. What
// does not average out is an acceleration sustained over seconds: a vehicle braking at 0.6 g for
// 3 s or cornering at 0.4 g for 10 s tilts the low-passed vector by up to 20 deg, slowly enough
// that the filter, following it, never sees a large innovation. So the gate compares the fast
// average with a slower gravity reference in the same frame (held while rejecting) and rejects
// the tilt update while they differ by more than rejection_angle_deg; the gyroscope carries the
// tilt meanwhile (0.3 deg/s/sqrt(Hz): 1 deg in 10 s). The EKF/UKF run three gates, one per
// body axis, each on that component of the deviation (AttitudeEstimator): braking and
// accelerating move the measured direction along the forward axis only (its body-x component,
// which carries pitch), cornering along the lateral axis only (body y, roll), so each manoeuvre
// rejects just the information it spoils and the filter keeps correcting the other angle, each
// gate with its own budget. Rejection is
// bounded in time (max_rejection_time_s in total, recovered rejection_factor times faster while
// within the gate): a tilt that stays different for longer is the truth the gyroscope missed, and
// is then accepted, as VQF does with a disturbed magnetic field.
#pragma once

#include <Eigen/Core>

namespace ecompass::fusion {

struct LinearAccelerationParams {
  double gravity_mps2 = 9.80665;  // standard gravity. m/s^2
  double tolerance_mps2 = 0.5;    // | |f| - g | above which the sample is flagged. m/s^2. 0.5
  // Factor of the additive variance (| |f| - g | / g)^2. Default 0.1: 1 would treat every
  // sample's worst case as independent, but shaking and vibration (most of hand-held motion)
  // average out over a fraction of a second, and the norm excess mostly lies along gravity.
  double weight = 0.1;

  // Gate of the EKF/UKF (LinearAccelerationGate): the angle between the fast average and the
  // gravity reference above which the tilt update is rejected. deg. Default 2: the tilt error a
  // vehicle's compass can afford (x tan(dip) in heading: 3.5 deg at a dip of 60 deg), reached
  // within 0.3 s by braking at 0.6 g.
  double rejection_angle_deg = 2.0;
  // Once rejecting, the gate releases only below this angle. deg. Default 0.5: the fast average
  // returns from a sustained acceleration with its 3 s time constant, and accepting its tail
  // from 2 deg down would tilt the filter (2 s time constant) by most of a degree.
  double release_angle_deg = 0.5;
  // Both angles are widened by this many times the residual the fast average leaves of the
  // motion's high-frequency part (InertialAccelLowpass::residual_bound, as an angle against g):
  // shaking the module by hand at several g leaves degrees in a 3 s average, a road vehicle's
  // vibration hundredths. Default 3.
  double residual_sigmas = 3.0;
  // Longest total rejection; past it the tilt update is applied again. s. Default 40: a road
  // vehicle's sustained accelerations follow each other within a minute (the simulator's drive:
  // 9.5 s at 0.25 g, a 3 s stop at 0.6 g, 5.5 s at 0.23 g, a 10 s curve, each plus the
  // low-pass's ~7 s memory of it), and with 20 s the budget, recovered at only twice real time
  // in between, ran out before the roundabout's exit (seed 3: pitch error 5.8 deg there; over
  // the ten seeds worst heading |error| 3.99 -> 3.06 deg with 40 s). Short enough that a
  // gyro-missed tilt is corrected within two minutes.
  double max_rejection_time_s = 40.0;
  // The rejection budget is recovered this many times faster than it is spent. Default 2.
  double rejection_factor = 2.0;
};

struct LinearAccelerationResult {
  bool disturbed = false;       // HEADING_FLAG_ACCEL_DISTURBED
  double added_variance = 0.0;  // rad^2, added to the tilt-update variance
};

LinearAccelerationResult detect_linear_acceleration(const Eigen::Vector3d& specific_force,
                                                    const LinearAccelerationParams& params);

struct LinearAccelerationGateResult {
  bool disturbed = false;  // HEADING_FLAG_ACCEL_DISTURBED: the low-passed force is not gravity
  bool reject = false;     // skip the tilt update
  double angle_rad = 0.0;  // between the fast average and the gravity reference
};

class LinearAccelerationGate {
 public:
  using Params = LinearAccelerationParams;

  struct State {
    double rejection_time = 0.0;  // rejection budget spent. s
    bool disturbed = false;  // above rejection_angle_deg and not yet back below release_angle_deg
  };

  explicit LinearAccelerationGate(Params params = {});

  // `angle_rad` the fast average's deviation from the gravity reference (>= 0; the estimator
  // passes one body-axis component of it per gate), `residual` what the average leaves of
  // high-frequency motion (m/s^2), dt (s) since the previous accelerometer sample.
  LinearAccelerationGateResult update(double angle_rad, double residual, double dt);

  const State& state() const { return state_; }
  void set_state(const State& state) { state_ = state; }
  const Params& params() const { return params_; }
  void reset() { state_ = State{}; }

 private:
  Params params_;
  State state_;
  double min_angle_rad_ = 0.0, release_angle_rad_ = 0.0;
};

}  // namespace ecompass::fusion
