#include "ecompass/fusion/rotation.hpp"

#include <algorithm>
#include <cmath>

namespace ecompass::fusion {

double wrap_pi(double angle_rad) {
  double a = std::remainder(angle_rad, 2.0 * kPi);  // [-pi, pi]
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
  const double angle = v.norm();
  if (angle < 1e-8) {
    // Second-order series keeps the result unit length to rounding.
    Eigen::Quaterniond q(1.0 - angle * angle / 8.0, 0.5 * v.x(), 0.5 * v.y(), 0.5 * v.z());
    return q.normalized();
  }
  const double s = std::sin(0.5 * angle) / angle;
  return Eigen::Quaterniond(std::cos(0.5 * angle), s * v.x(), s * v.y(), s * v.z());
}

Eigen::Vector3d quaternion_log(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in;
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();  // shortest rotation
  const Eigen::Vector3d v = q.vec();
  const double s = v.norm();
  if (s < 1e-12) return 2.0 * v;
  const double angle = 2.0 * std::atan2(s, q.w());
  return (angle / s) * v;
}

double horizontal_field_angle(const Eigen::Quaterniond& body_to_world,
                              const Eigen::Vector3d& mag_body) {
  const Eigen::Vector3d m = body_to_world * mag_body;
  return std::atan2(m.y(), m.x());
}

}  // namespace ecompass::fusion
