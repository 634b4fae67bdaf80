// What the ROS 2 topics carry, built from our values and already in ROS's conventions
// (ros_frames.hpp): the contents of sensor_msgs/Imu, sensor_msgs/MagneticField and the heading's
// geometry_msgs/Vector3Stamped, without the DDS types (ros2_publisher fills those). DDS-free,
// unit tested (tests/unit/ros2_test).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>

#include "ecompass/fusion/attitude_estimator.hpp"
#include "ros_frames.hpp"

namespace ecompass::ros2 {

// sensor_msgs/Imu. A quantity without an estimate is NaN with -1 in element 0 of its covariance.
struct ImuContent {
  std::int64_t stamp_ns = 0;
  Eigen::Quaterniond orientation;  // body FLU -> ENU
  Covariance3 orientation_covariance{};
  Eigen::Vector3d angular_velocity;  // rad/s, body FLU
  Covariance3 angular_velocity_covariance{};
  Eigen::Vector3d linear_acceleration;  // m/s^2, body FLU, specific force (+9.81 up at rest)
  Covariance3 linear_acceleration_covariance{};
};

// sensor_msgs/MagneticField.
struct MagContent {
  std::int64_t stamp_ns = 0;
  Eigen::Vector3d field_T;   // tesla, body FLU
  Covariance3 covariance{};  // all zeros: unknown, as the message documents
};
MagContent mag_content(std::int64_t stamp_ns, const Eigen::Vector3d& field_uT_frd);

// The heading topic's geometry_msgs/Vector3Stamped: x roll, y pitch, z heading, degrees, the
// aerospace (z-y-x) angles of body FRD against NED, so the numbers are those of
// ecompass::Heading: heading clockwise from north in [0, 360), pitch nose up positive, roll right
// side down positive. z is the true heading where the declination is known, else the magnetic
// one: the same north the Imu orientation is referenced to.
struct HeadingContent {
  std::int64_t stamp_ns = 0;
  Eigen::Vector3d roll_pitch_heading_deg;
};
HeadingContent heading_content(const fusion::AttitudeEstimate& e);

struct ImuInputsParams {
  // An accelerometer or gyroscope sample goes into an Imu message stamped t while it is at most
  // this far from t; older, the quantity has no estimate (-1). s. Default 0.1 (ten samples at
  // 100 Hz: the fusion's output and its inputs are never further apart while data flows).
  double max_age_s = 0.1;
};

// The newest accelerometer and gyroscope samples of one sensor module (body FRD), for the
// angular velocity and linear acceleration of its Imu messages.
class ImuInputs {
 public:
  explicit ImuInputs(ImuInputsParams params = {}) : params_(params) {}
  void set_gyro(std::int64_t stamp_ns, const Eigen::Vector3d& rate_radps_frd);
  void set_accel(std::int64_t stamp_ns, const Eigen::Vector3d& specific_force_mps2_frd);
  // An Imu stamped `stamp_ns` with the orientation unknown and the rates and accelerations that
  // are recent enough (covariances all zeros: their variances are not known, only the values).
  ImuContent imu(std::int64_t stamp_ns) const;
  // The same with the estimate's orientation (-1 while it has none) and its covariance from the
  // roll, pitch and heading sigmas (about x, y and z; radians squared).
  ImuContent imu(const fusion::AttitudeEstimate& e) const;

 private:
  struct Stamped {
    std::int64_t stamp_ns = 0;
    std::optional<Eigen::Vector3d> value;
  };
  bool fresh(const Stamped& s, std::int64_t stamp_ns) const;
  ImuInputsParams params_;
  Stamped gyro_, accel_;
};

}  // namespace ecompass::ros2
