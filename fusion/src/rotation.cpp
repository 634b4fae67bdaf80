#include "ecompass/fusion/rotation.hpp"

#include <algorithm>
#include <cmath>

namespace ecompass::fusion {

namespace {
// Below this squared angle (rad^2) exp and log use their series (see there).
constexpr double kSeriesAngleSquared = 0.01;
}  // namespace

double wrap_pi(double angle_rad) {
  if (angle_rad > -kPi && angle_rad <= kPi) return angle_rad;  // the usual case, as is
  double a = std::remainder(angle_rad, 2.0 * kPi);             // [-pi, pi]
  if (a <= -kPi) a += 2.0 * kPi;
  return a;
}

double wrap_two_pi(double angle_rad) {
  double a = std::fmod(angle_rad, 2.0 * kPi);
  if (a < 0.0) a += 2.0 * kPi;
  if (a >= 2.0 * kPi) a = 0.0;  // fmod rounding of tiny negatives
  return a;
}

Eigen::Quaterniond quaternion_from_euler(double roll, double pitch, double heading) {
  const double cr = std::cos(0.5 * roll), sr = std::sin(0.5 * roll);
  const double cp = std::cos(0.5 * pitch), sp = std::sin(0.5 * pitch);
  const double cy = std::cos(0.5 * heading), sy = std::sin(0.5 * heading);
  return Eigen::Quaterniond(cy * cp * cr + sy * sp * sr, cy * cp * sr - sy * sp * cr,
                            cy * sp * cr + sy * cp * sr, sy * cp * cr - cy * sp * sr);
}

EulerAngles euler_from_quaternion(const Eigen::Quaterniond& q) {
  const double w = q.w(), x = q.x(), y = q.y(), z = q.z();
  EulerAngles e;
  e.roll = std::atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y));
  e.pitch = std::asin(std::clamp(2.0 * (w * y - z * x), -1.0, 1.0));
  e.heading = wrap_two_pi(std::atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)));
  return e;
}

Eigen::Quaterniond quaternion_exp(const Eigen::Vector3d& v) {
  const double a2 = v.squaredNorm();
  if (a2 < kSeriesAngleSquared) {
    // Taylor series of cos(a/2) and sin(a/2)/a to a^6: the next terms are below 1e-15 for
    // a < 0.1 rad, so this is exact to rounding and spares the trigonometry at every gyro step
    // (a rate of 5 rad/s at 286 Hz turns 0.02 rad per step).
    const double c = 1.0 - a2 / 8.0 * (1.0 - a2 / 48.0 * (1.0 - a2 / 120.0));
    const double s = 0.5 * (1.0 - a2 / 24.0 * (1.0 - a2 / 80.0 * (1.0 - a2 / 168.0)));
    return Eigen::Quaterniond(c, s * v.x(), s * v.y(), s * v.z());
  }
  const double angle = std::sqrt(a2);
  const double s = std::sin(0.5 * angle) / angle;
  return Eigen::Quaterniond(std::cos(0.5 * angle), s * v.x(), s * v.y(), s * v.z());
}

Eigen::Vector3d quaternion_log(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in;
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();  // shortest rotation
  const Eigen::Vector3d v = q.vec();
  const double s2 = v.squaredNorm();
  if (s2 < kSeriesAngleSquared * q.w() * q.w()) {
    // 2 atan(s / w) / s as its series in r = (s / w)^2 to r^5 (relative error < 1e-13 for
    // r < 0.01): the UKF takes this log of every sigma point at every step, all small rotations.
    const double r = s2 / (q.w() * q.w());
    const double k =
        2.0 / q.w() *
        (1.0 - r * (1.0 / 3.0 - r * (1.0 / 5.0 - r * (1.0 / 7.0 - r * (1.0 / 9.0 - r / 11.0)))));
    return k * v;
  }
  const double s = std::sqrt(s2);
  const double angle = 2.0 * std::atan2(s, q.w());
  return (angle / s) * v;
}

double horizontal_field_angle(const Eigen::Quaterniond& body_to_world,
                              const Eigen::Vector3d& mag_body) {
  const Eigen::Vector3d m = body_to_world * mag_body;
  return std::atan2(m.y(), m.x());
}

}  // namespace ecompass::fusion
