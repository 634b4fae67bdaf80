#include "ros_messages.hpp"

#include <cmath>
#include <cstdlib>
#include <limits>

namespace ecompass::ros2 {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kRadPerDeg = M_PI / 180.0;
const Eigen::Vector3d kUnknownVector(kNaN, kNaN, kNaN);
}  // namespace

MagContent mag_content(std::int64_t stamp_ns, const Eigen::Vector3d& field_uT_frd) {
  MagContent m;
  m.stamp_ns = stamp_ns;
  m.field_T = flu_from_frd(field_uT_frd) * kTeslaPerMicrotesla;
  return m;
}

HeadingContent heading_content(const fusion::AttitudeEstimate& e) {
  const double heading =
      std::isnan(e.true_heading_deg) ? e.magnetic_heading_deg : e.true_heading_deg;
  return {e.stamp_ns, {e.roll_deg, e.pitch_deg, heading}};
}

void ImuInputs::set_gyro(std::int64_t stamp_ns, const Eigen::Vector3d& rate_radps_frd) {
  gyro_ = {stamp_ns, rate_radps_frd};
}

void ImuInputs::set_accel(std::int64_t stamp_ns, const Eigen::Vector3d& specific_force_mps2_frd) {
  accel_ = {stamp_ns, specific_force_mps2_frd};
}

bool ImuInputs::fresh(const Stamped& s, std::int64_t stamp_ns) const {
  if (!s.value) return false;
  const double apart_s = std::abs(static_cast<double>(stamp_ns - s.stamp_ns)) * 1e-9;
  return apart_s <= params_.max_age_s;
}

ImuContent ImuInputs::imu(std::int64_t stamp_ns) const {
  ImuContent m;
  m.stamp_ns = stamp_ns;
  m.orientation = Eigen::Quaterniond(kNaN, kNaN, kNaN, kNaN);
  m.orientation_covariance = no_estimate_covariance();
  const bool gyro = fresh(gyro_, stamp_ns), accel = fresh(accel_, stamp_ns);
  m.angular_velocity = gyro ? flu_from_frd(*gyro_.value) : kUnknownVector;
  if (!gyro) m.angular_velocity_covariance = no_estimate_covariance();
  m.linear_acceleration = accel ? flu_from_frd(*accel_.value) : kUnknownVector;
  if (!accel) m.linear_acceleration_covariance = no_estimate_covariance();
  return m;
}

ImuContent ImuInputs::imu(const fusion::AttitudeEstimate& e) const {
  ImuContent m = imu(e.stamp_ns);
  if (!e.valid || !e.orientation.coeffs().allFinite()) return m;
  m.orientation = enu_flu_from_ned_frd(e.orientation.normalized());
  m.orientation_covariance = diagonal_covariance(
      Eigen::Vector3d(e.roll_sigma_deg, e.pitch_sigma_deg, e.heading_sigma_deg) * kRadPerDeg);
  return m;
}

}  // namespace ecompass::ros2
