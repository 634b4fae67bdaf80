#include "ros_frames.hpp"

#include <cmath>
#include <limits>

namespace ecompass::ros2 {

namespace {
// Half turn about x: FLU -> FRD and back (its own inverse).
const Eigen::Quaterniond kFrdFromFlu(0.0, 1.0, 0.0, 0.0);
// Half turn about (1, 1, 0)/sqrt(2): NED -> ENU and back (x <-> y, z -> -z).
const Eigen::Quaterniond kEnuFromNed(0.0, M_SQRT1_2, M_SQRT1_2, 0.0);
}  // namespace

Eigen::Vector3d flu_from_frd(const Eigen::Vector3d& v_frd) {
  return {v_frd.x(), -v_frd.y(), -v_frd.z()};
}

Eigen::Vector3d enu_from_ned(const Eigen::Vector3d& v_ned) {
  return {v_ned.y(), v_ned.x(), -v_ned.z()};
}

Eigen::Quaterniond enu_flu_from_ned_frd(const Eigen::Quaterniond& q_ned_frd) {
  // v_enu = E v_ned = E q v_frd = E q F v_flu.
  Eigen::Quaterniond q = kEnuFromNed * q_ned_frd * kFrdFromFlu;
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  return q;
}

std::optional<RosTime> ros_time_from_ns(std::int64_t ns) {
  if (ns < 0) return std::nullopt;
  const std::int64_t sec = ns / 1000000000;
  if (sec > std::numeric_limits<std::int32_t>::max()) return std::nullopt;
  return RosTime{static_cast<std::int32_t>(sec), static_cast<std::uint32_t>(ns % 1000000000)};
}

Covariance3 diagonal_covariance(const Eigen::Vector3d& sigma) {
  Covariance3 c{};
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(sigma[i]) || sigma[i] < 0) return Covariance3{};
    c[static_cast<std::size_t>(4 * i)] = sigma[i] * sigma[i];
  }
  return c;
}

Covariance3 no_estimate_covariance() {
  Covariance3 c{};
  c[0] = -1.0;
  return c;
}

}  // namespace ecompass::ros2
