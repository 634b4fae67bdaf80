// Rotation helpers shared by the fusion filters. Conventions (DESIGN.md): body FRD, world NED,
// quaternion (w,x,y,z) rotates body vectors into NED, Euler angles ZYX (heading psi about down,
// pitch theta about the new right axis, roll phi about forward): R = Rz(psi) Ry(theta) Rx(phi).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace ecompass::fusion {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;
constexpr double kRadToDeg = 180.0 / kPi;

// Angle wrapped into (-pi, pi].
double wrap_pi(double angle_rad);
// Angle wrapped into [0, 2 pi).
double wrap_two_pi(double angle_rad);

// Roll, pitch, heading (rad) in ZYX order.
struct EulerAngles {
  double roll = 0.0;     // [-pi, pi]
  double pitch = 0.0;    // [-pi/2, pi/2]
  double heading = 0.0;  // [0, 2 pi)
};

Eigen::Quaterniond quaternion_from_euler(double roll, double pitch, double heading);
// Defined everywhere; at |pitch| = 90 deg the split between roll and heading is arbitrary.
EulerAngles euler_from_quaternion(const Eigen::Quaterniond& q);

// Rotation vector -> quaternion (exact, small angles handled).
Eigen::Quaterniond quaternion_exp(const Eigen::Vector3d& rotation_vector);
// Quaternion -> rotation vector in (-pi, pi] (shortest rotation).
Eigen::Vector3d quaternion_log(const Eigen::Quaterniond& q);

// Heading of the body's magnetic measurement after rotating it into the world frame with
// `body_to_world`: the angle (rad) of the horizontal component from north (positive east).
// For the true attitude (in the magnetic frame) this is zero; it is defined at any tilt.
double horizontal_field_angle(const Eigen::Quaterniond& body_to_world,
                              const Eigen::Vector3d& mag_body);

}  // namespace ecompass::fusion
