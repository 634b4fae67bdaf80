#include "ecompass/fusion/tilt_compensator.hpp"

#include <cmath>

#include "ecompass/fusion/rotation.hpp"

namespace ecompass::fusion {

TiltCompensator::TiltCompensator(TiltCompensatorParams params)
    : params_(params), cos_gimbal_(std::cos(params.gimbal_threshold_deg * kDegToRad)) {}

TiltSolution TiltCompensator::solve_tilt(const Eigen::Vector3d& f,
                                         std::optional<double> roll_hint) const {
  TiltSolution s;
  const double norm = f.norm();
  if (!std::isfinite(norm) || norm <= 0.0) return s;
  const double fyz = std::hypot(f.y(), f.z());
  s.pitch = std::atan2(f.x(), fyz);
  // cos(pitch) = fyz / |f|: below cos(threshold) the roll direction is noise.
  if (fyz < cos_gimbal_ * norm) {
    s.gimbal = true;
    s.roll = roll_hint.value_or(0.0);
  } else {
    s.roll = std::atan2(-f.y(), -f.z());
  }
  s.valid = true;
  return s;
}

double TiltCompensator::tilt_compensated_heading(const Eigen::Vector3d& m, double roll,
                                                 double pitch) {
  const double cr = std::cos(roll), sr = std::sin(roll);
  const double cp = std::cos(pitch), sp = std::sin(pitch);
  const double xh = m.x() * cp + m.y() * sp * sr + m.z() * sp * cr;
  const double yh = m.y() * cr - m.z() * sr;
  return wrap_two_pi(std::atan2(-yh, xh));
}

TiltSolution TiltCompensator::solve(const Eigen::Vector3d& f, const Eigen::Vector3d& mag,
                                    std::optional<double> roll_hint) const {
  TiltSolution s = solve_tilt(f, roll_hint);
  if (!s.valid) return s;
  const double mn = mag.norm();
  if (!std::isfinite(mn) || mn <= 0.0) {
    s.valid = false;
    return s;
  }
  s.heading = tilt_compensated_heading(mag, s.roll, s.pitch);
  return s;
}

}  // namespace ecompass::fusion
