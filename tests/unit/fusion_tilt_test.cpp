// TiltCompensator over the whole range of roll, pitch and heading, its gimbal behaviour, and the
// rotation helpers.
#include <gtest/gtest.h>

#include <limits>

#include "ecompass/fusion/rotation.hpp"
#include "ecompass/fusion/tilt_compensator.hpp"
#include "fusion_synthetic.hpp"

using namespace ecompass::fusion;
using namespace ecompass::fusion::test;

TEST(FusionTilt, RecoversRollPitchHeadingOverTheFullRange) {
  const TiltCompensator tilt;
  int checked = 0;
  for (double roll = -180.0; roll <= 180.0; roll += 15.0) {
    for (double pitch = -84.0; pitch <= 84.0; pitch += 12.0) {
      for (double heading = 0.0; heading < 360.0; heading += 22.5) {
        const Eigen::Quaterniond q =
            quaternion_from_euler(roll * kDegToRad, pitch * kDegToRad, heading * kDegToRad);
        const TiltSolution s = tilt.solve(accel_at(q), mag_at(q));
        ASSERT_TRUE(s.valid);
        EXPECT_FALSE(s.gimbal);
        // Roll +-180 are the same attitude.
        EXPECT_NEAR(heading_diff_deg(s.roll * kRadToDeg, roll), 0.0, 1e-9) << roll << " " << pitch;
        EXPECT_NEAR(s.pitch * kRadToDeg, pitch, 1e-9);
        EXPECT_NEAR(heading_diff_deg(s.heading * kRadToDeg, heading), 0.0, 1e-9)
            << roll << " " << pitch << " " << heading;
        EXPECT_GE(s.heading, 0.0);
        EXPECT_LT(s.heading, 2.0 * kPi);
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 3000);
}

TEST(FusionTilt, MatchesThePaperFormulaWithinItsRange) {
  // Within +-90 deg roll the paper's arctan forms and the atan2 forms agree.
  const double roll = 20.0 * kDegToRad, pitch = -35.0 * kDegToRad;
  const Eigen::Quaterniond q = quaternion_from_euler(roll, pitch, 1.0);
  const Eigen::Vector3d f = accel_at(q);
  const double paper_roll = std::atan(f.y() / f.z());
  const double paper_pitch = std::atan(f.x() / std::hypot(f.y(), f.z()));
  const TiltSolution s = TiltCompensator().solve(f, mag_at(q));
  EXPECT_NEAR(s.roll, paper_roll, 1e-12);
  EXPECT_NEAR(s.pitch, paper_pitch, 1e-12);
}

TEST(FusionTilt, NearVerticalHoldsRollAndFlagsGimbal) {
  const TiltCompensator tilt;  // threshold 85 deg
  for (double pitch : {86.0, 89.0, 90.0, -88.0, -90.0}) {
    const double roll = 30.0 * kDegToRad, heading = 200.0 * kDegToRad;
    const Eigen::Quaterniond q = quaternion_from_euler(roll, pitch * kDegToRad, heading);
    const TiltSolution s = tilt.solve(accel_at(q), mag_at(q), roll);
    ASSERT_TRUE(s.valid);
    EXPECT_TRUE(s.gimbal) << pitch;
    EXPECT_DOUBLE_EQ(s.roll, roll);  // held at the hint
    EXPECT_NEAR(s.pitch * kRadToDeg, pitch, 1e-6);
    // With the correct roll held, heading is still right (up to the pitch=+-90 singularity).
    if (std::abs(pitch) < 90.0) {
      EXPECT_NEAR(heading_diff_deg(s.heading * kRadToDeg, 200.0), 0.0, 1e-6);
    }
    EXPECT_TRUE(std::isfinite(s.heading));
    // Without a hint, roll is defined as 0 and the heading absorbs it: still finite.
    const TiltSolution s0 = tilt.solve(accel_at(q), mag_at(q));
    EXPECT_TRUE(s0.gimbal);
    EXPECT_EQ(s0.roll, 0.0);
    EXPECT_TRUE(std::isfinite(s0.heading));
  }
}

TEST(FusionTilt, InvalidInputIsReportedNotComputed) {
  const TiltCompensator tilt;
  EXPECT_FALSE(tilt.solve(Eigen::Vector3d::Zero(), Eigen::Vector3d(1, 0, 0)).valid);
  EXPECT_FALSE(tilt.solve(Eigen::Vector3d(0, 0, -9.8), Eigen::Vector3d::Zero()).valid);
  EXPECT_FALSE(tilt.solve(Eigen::Vector3d(std::numeric_limits<double>::quiet_NaN(), 0, -9.8),
                          Eigen::Vector3d(1, 0, 0))
                   .valid);
}

TEST(FusionRotation, EulerRoundTripAndWrap) {
  for (double r = -170; r <= 170; r += 34)
    for (double p = -80; p <= 80; p += 20)
      for (double h = 0; h < 360; h += 45) {
        const EulerAngles e = euler_from_quaternion(
            quaternion_from_euler(r * kDegToRad, p * kDegToRad, h * kDegToRad));
        EXPECT_NEAR(e.roll * kRadToDeg, r, 1e-9);
        EXPECT_NEAR(e.pitch * kRadToDeg, p, 1e-9);
        EXPECT_NEAR(heading_diff_deg(e.heading * kRadToDeg, h), 0.0, 1e-9);
      }
  EXPECT_NEAR(wrap_pi(3.5 * kPi), -0.5 * kPi, 1e-12);
  EXPECT_NEAR(wrap_pi(-kPi), kPi, 1e-12);
  EXPECT_NEAR(wrap_two_pi(-0.1), 2 * kPi - 0.1, 1e-12);
  const Eigen::Vector3d v(0.3, -0.2, 1.1);
  EXPECT_TRUE(quaternion_log(quaternion_exp(v)).isApprox(v, 1e-12));
}
