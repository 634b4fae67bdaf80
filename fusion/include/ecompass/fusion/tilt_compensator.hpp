// Tilt compensation of the paper's method, in forms valid over the whole range.
//
//   roll  = atan2(-f_y, -f_z)                       [-180, 180] deg
//   pitch = atan2(f_x, sqrt(f_y^2 + f_z^2))         [-90, 90] deg
//   XH = mx cos(pitch) + my sin(pitch) sin(roll) + mz sin(pitch) cos(roll)
//   YH = my cos(roll) - mz sin(roll)
//   heading = atan2(-YH, XH)                        [0, 360) deg, magnetic
//
// f is the specific force in body FRD (about (0, 0, -9.81) m/s^2 level at rest): it equals
// R^T (0, 0, -g), whose components are g (sin(pitch), -sin(roll) cos(pitch), -cos(roll)
// cos(pitch)). The paper's arctan forms are limited to +-90 deg; the atan2 forms above are not.
//
// Near pitch +-90 deg the accelerometer no longer determines roll (f_y, f_z -> 0) and only a
// combination of roll and heading is observable. Defined behaviour there: when |pitch| exceeds
// Params::gimbal_threshold_deg the roll is held at the caller's previous value (`roll_hint`, 0
// without one), heading is computed with that roll, and `gimbal` is set.
#pragma once

#include <Eigen/Core>
#include <optional>

namespace ecompass::fusion {

struct TiltCompensatorParams {
  // |pitch| above which roll is held and the solution flagged (HEADING_FLAG_GIMBAL). deg. 85.
  double gimbal_threshold_deg = 85.0;
};

struct TiltSolution {
  double roll = 0.0;     // rad, [-pi, pi]
  double pitch = 0.0;    // rad, [-pi/2, pi/2]
  double heading = 0.0;  // rad, [0, 2 pi), clockwise from magnetic north
  bool gimbal = false;   // |pitch| > gimbal threshold: roll held, heading ill-conditioned
  bool valid = false;    // false for a zero or non-finite accelerometer or magnetometer vector
};

class TiltCompensator {
 public:
  explicit TiltCompensator(TiltCompensatorParams params = {});

  // Roll and pitch from the accelerometer, heading from the magnetometer rotated into the
  // horizontal plane. `roll_hint` (rad) is used only in the gimbal zone.
  TiltSolution solve(const Eigen::Vector3d& specific_force, const Eigen::Vector3d& mag,
                     std::optional<double> roll_hint = std::nullopt) const;
  // Roll and pitch only (heading left 0).
  TiltSolution solve_tilt(const Eigen::Vector3d& specific_force,
                          std::optional<double> roll_hint = std::nullopt) const;
  // Heading (rad, [0, 2 pi)) of `mag` for a given roll and pitch: the paper's XH/YH formulas.
  static double tilt_compensated_heading(const Eigen::Vector3d& mag, double roll, double pitch);

  const TiltCompensatorParams& params() const { return params_; }

 private:
  TiltCompensatorParams params_;
  double cos_gimbal_ = 0.0;  // cos(gimbal threshold), derived once
};

}  // namespace ecompass::fusion
