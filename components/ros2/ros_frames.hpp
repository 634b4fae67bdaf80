// Our conventions -> ROS's (REP 103 "Standard Units of Measure and Coordinate Conventions",
// REP 145 "Conventions for IMU Sensor Drivers"). DDS-free, unit tested (tests/unit/ros2_test).
//   ours: body FRD (x forward, y right, z down), world NED, uT, quaternion (w, x, y, z) rotating
//         body vectors into NED, time int64 ns since the Unix epoch;
//   ROS:  body FLU (x forward, y left, z up), world ENU, tesla, quaternion (x, y, z, w) rotating
//         body vectors into ENU, time builtin_interfaces/Time {int32 sec, uint32 nanosec}.
// Both body frames share x, so a body vector changes sign in y and z (a half turn about x); the
// world frames swap north and east and flip the vertical (a half turn about the horizontal axis
// halfway between north and east). Heading psi clockwise from north becomes ROS yaw 90 - psi
// counter-clockwise from east; roll keeps its sign, pitch changes it (nose up is negative about
// FLU's y, which points left).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <optional>

namespace ecompass::ros2 {

// A body vector (accelerometer, gyroscope, magnetometer) from FRD to FLU.
Eigen::Vector3d flu_from_frd(const Eigen::Vector3d& v_frd);
// A world vector from NED to ENU.
Eigen::Vector3d enu_from_ned(const Eigen::Vector3d& v_ned);

// The orientation q_ned_frd (body FRD -> NED) as ROS's q_enu_flu (body FLU -> ENU), with w >= 0
// (q and -q are the same rotation; one sign keeps the output comparable).
Eigen::Quaterniond enu_flu_from_ned_frd(const Eigen::Quaterniond& q_ned_frd);

inline constexpr double kTeslaPerMicrotesla = 1e-6;

// builtin_interfaces/Time.
struct RosTime {
  std::int32_t sec = 0;
  std::uint32_t nanosec = 0;  // 0 .. 999,999,999
};
// ns since the epoch as a ROS Time; nullopt where it has none: before 1970 or after
// 2038-01-19T03:14:07Z, where int32 sec ends (the caller refuses and counts the sample rather
// than wrap it).
std::optional<RosTime> ros_time_from_ns(std::int64_t ns);

// A row-major 3x3 covariance (float64[9] in sensor_msgs).
using Covariance3 = std::array<double, 9>;
// Variances sigma^2 on the diagonal, zero elsewhere (errors taken as uncorrelated). Any sigma not
// finite or negative: no covariance is known, which sensor_msgs spells as all zeros.
Covariance3 diagonal_covariance(const Eigen::Vector3d& sigma);
// "No estimate of this quantity": -1 in element 0, as sensor_msgs/Imu documents; readers
// disregard the quantity.
Covariance3 no_estimate_covariance();

}  // namespace ecompass::ros2
