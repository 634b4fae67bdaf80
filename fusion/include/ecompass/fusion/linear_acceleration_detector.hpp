// Linear acceleration from the specific-force norm against gravity (as MATLAB ahrsfilter and
// x-io Fusion's acceleration rejection): the accelerometer measures gravity only when the
// sensor does not accelerate, so a norm far from g means the direction is not "down" either.
//
// De-weighting: a linear acceleration a tilts the measured direction by up to |a|/g rad, and
// | |f| - g | is a lower bound of |a|. The tilt update's variance therefore gets the additive
// term weight * (| |f| - g | / g)^2 (rad^2) on top of the noise-density variance. This is the
// known size of the error, not a switch: a vibration that averages out still contributes, while
// a large acceleration is down-weighted in proportion. The sample is flagged (ACCEL_DISTURBED)
// when | |f| - g | exceeds the tolerance.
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
};

struct LinearAccelerationResult {
  bool disturbed = false;       // HEADING_FLAG_ACCEL_DISTURBED
  double added_variance = 0.0;  // rad^2, added to the tilt-update variance
};

LinearAccelerationResult detect_linear_acceleration(const Eigen::Vector3d& specific_force,
                                                    const LinearAccelerationParams& params);

}  // namespace ecompass::fusion
