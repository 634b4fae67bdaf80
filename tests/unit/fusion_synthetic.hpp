// Synthetic sensor readings for the fusion tests: exact accelerometer, magnetometer and gyroscope
// values of a known attitude in a known Earth field, optionally with deterministic noise.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "ecompass/fusion/rotation.hpp"

namespace ecompass::fusion::test {

constexpr double kG = 9.80665;

// Earth field in magnetic NED: strength (uT) and dip (deg, positive down).
inline Eigen::Vector3d earth_field(double strength_uT = 50.0, double dip_deg = 60.0) {
  const double d = dip_deg * kDegToRad;
  return strength_uT * Eigen::Vector3d(std::cos(d), 0.0, std::sin(d));
}

// Specific force (m/s^2, body) of a body at rest with orientation q (body -> NED).
inline Eigen::Vector3d accel_at(const Eigen::Quaterniond& q) {
  return q.conjugate() * Eigen::Vector3d(0.0, 0.0, -kG);
}

inline Eigen::Vector3d mag_at(const Eigen::Quaterniond& q,
                              const Eigen::Vector3d& field_ned = earth_field()) {
  return q.conjugate() * field_ned;
}

struct Noise {
  explicit Noise(unsigned seed = 1) : rng(seed) {}
  // One draw per axis in a fixed order. (Drawn inside the Vector3d constructor's arguments, the
  // order was the compiler's: gcc drew z, y, x and clang x, y, z, so a clang build fed the tests
  // other noise. z, y, x keeps the noise the gcc-built tests were pinned with.)
  Eigen::Vector3d vec(double sigma) {
    const double z = sigma * normal(rng);
    const double y = sigma * normal(rng);
    const double x = sigma * normal(rng);
    return Eigen::Vector3d(x, y, z);
  }
  std::mt19937 rng;
  std::normal_distribution<double> normal{0.0, 1.0};
};

// Smallest angle between two orientations, deg.
inline double angle_between_deg(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return a.angularDistance(b) * kRadToDeg;
}

// Heading difference wrapped into (-180, 180], deg.
inline double heading_diff_deg(double a_deg, double b_deg) {
  return wrap_pi((a_deg - b_deg) * kDegToRad) * kRadToDeg;
}

}  // namespace ecompass::fusion::test
