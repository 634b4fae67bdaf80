// The ROS 2 conversion core (components/ros2: ros_frames, ros_messages, ros_names) against
// hand-worked cases. Conventions: ours body FRD / world NED / uT; ROS (REP 103, REP 145) body
// FLU / world ENU / tesla, yaw counter-clockwise from east.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "ros_frames.hpp"
#include "ros_messages.hpp"
#include "ros_names.hpp"

namespace ecompass::ros2 {
namespace {

constexpr double kDeg = M_PI / 180.0;

// Body FRD -> NED from heading psi, pitch theta, roll phi (aerospace z-y-x, degrees).
Eigen::Quaterniond ned_frd(double heading_deg, double pitch_deg, double roll_deg) {
  return Eigen::AngleAxisd(heading_deg * kDeg, Eigen::Vector3d::UnitZ()) *
         Eigen::AngleAxisd(pitch_deg * kDeg, Eigen::Vector3d::UnitY()) *
         Eigen::AngleAxisd(roll_deg * kDeg, Eigen::Vector3d::UnitX());
}

// q against (x, y, z, w); -q is the same rotation, and with w = 0 either sign may come out.
void expect_quaternion(Eigen::Quaterniond q, double x, double y, double z, double w) {
  if (q.coeffs().dot(Eigen::Vector4d(x, y, z, w)) < 0) q.coeffs() = -q.coeffs();
  EXPECT_NEAR(q.x(), x, 1e-12);
  EXPECT_NEAR(q.y(), y, 1e-12);
  EXPECT_NEAR(q.z(), z, 1e-12);
  EXPECT_NEAR(q.w(), w, 1e-12);
}

TEST(RosFrames, BodyVectorsFrdToFlu) {
  // At rest and level the accelerometer's specific force points up: FRD z -9.81, FLU z +9.81.
  const Eigen::Vector3d f = flu_from_frd({0.0, 0.0, -9.81});
  EXPECT_DOUBLE_EQ(f.z(), 9.81);
  const Eigen::Vector3d v = flu_from_frd({1.0, 2.0, 3.0});
  EXPECT_EQ(v, Eigen::Vector3d(1.0, -2.0, -3.0));
}

TEST(RosFrames, WorldVectorsNedToEnu) {
  // North 20, east 5, down 45 uT -> east 5, north 20, up -45.
  EXPECT_EQ(enu_from_ned({20.0, 5.0, 45.0}), Eigen::Vector3d(5.0, 20.0, -45.0));
}

// Level, heading psi clockwise from north: ROS yaw 90 - psi counter-clockwise from east, i.e.
// q = (0, 0, sin(yaw/2), cos(yaw/2)) in ROS's (x, y, z, w) order.
TEST(RosFrames, LevelHeadingsBecomeEnuYaw) {
  const double h = M_SQRT1_2;
  expect_quaternion(enu_flu_from_ned_frd(ned_frd(0, 0, 0)), 0, 0, h, h);     // north: yaw 90
  expect_quaternion(enu_flu_from_ned_frd(ned_frd(90, 0, 0)), 0, 0, 0, 1);    // east: yaw 0
  expect_quaternion(enu_flu_from_ned_frd(ned_frd(180, 0, 0)), 0, 0, -h, h);  // south: yaw -90
  expect_quaternion(enu_flu_from_ned_frd(ned_frd(270, 0, 0)), 0, 0, 1, 0);   // west: yaw 180
}

// Heading 0, nose up 30 deg: ROS q = Rz(90) Ry(-30) (FLU's y points left, so nose up is
// negative). Worked by hand: w = cos45 cos15, x = sin45 sin15, y = -cos45 sin15,
// z = sin45 cos15, i.e. ((sqrt3 - 1)/4, -(sqrt3 - 1)/4, (sqrt3 + 1)/4, (sqrt3 + 1)/4).
TEST(RosFrames, PitchedNorthHandWorked) {
  const double a = (std::sqrt(3.0) - 1) / 4, b = (std::sqrt(3.0) + 1) / 4;
  const Eigen::Quaterniond q = enu_flu_from_ned_frd(ned_frd(0, 30, 0));
  expect_quaternion(q, a, -a, b, b);
  // The nose then points north and up in ENU: (0, cos30, sin30).
  const Eigen::Vector3d nose = q * Eigen::Vector3d::UnitX();
  EXPECT_NEAR(nose.x(), 0.0, 1e-12);
  EXPECT_NEAR(nose.y(), std::cos(30 * kDeg), 1e-12);
  EXPECT_NEAR(nose.z(), 0.5, 1e-12);
}

// Every heading 0/90/180/270 with roll and pitch: ROS's z-y-x angles are yaw 90 - psi,
// pitch -theta, roll phi; and a body vector maps to the same world direction either way.
TEST(RosFrames, HeadingsWithRollAndPitch) {
  for (double psi : {0.0, 90.0, 180.0, 270.0}) {
    for (auto [theta, phi] : {std::pair{20.0, 0.0}, {0.0, -35.0}, {15.0, 40.0}, {-60.0, 10.0}}) {
      SCOPED_TRACE(::testing::Message()
                   << "heading " << psi << " pitch " << theta << " roll " << phi);
      const Eigen::Quaterniond ours = ned_frd(psi, theta, phi);
      const Eigen::Quaterniond ros = enu_flu_from_ned_frd(ours);
      Eigen::Quaterniond want = Eigen::AngleAxisd((90 - psi) * kDeg, Eigen::Vector3d::UnitZ()) *
                                Eigen::AngleAxisd(-theta * kDeg, Eigen::Vector3d::UnitY()) *
                                Eigen::AngleAxisd(phi * kDeg, Eigen::Vector3d::UnitX());
      if (want.w() < 0) want.coeffs() = -want.coeffs();
      EXPECT_NEAR((ros.coeffs() - want.coeffs()).norm(), 0.0, 1e-12);
      EXPECT_GE(ros.w(), 0.0);
      const Eigen::Vector3d body_frd(0.3, -0.5, 0.8);
      const Eigen::Vector3d via_ours = enu_from_ned(ours * body_frd);
      const Eigen::Vector3d via_ros = ros * flu_from_frd(body_frd);
      EXPECT_NEAR((via_ours - via_ros).norm(), 0.0, 1e-12);
    }
  }
}

TEST(RosFrames, TimeFromNanoseconds) {
  const auto t = ros_time_from_ns(1'700'000'000'123'456'789);
  ASSERT_TRUE(t);
  EXPECT_EQ(t->sec, 1'700'000'000);
  EXPECT_EQ(t->nanosec, 123'456'789u);
  EXPECT_FALSE(ros_time_from_ns(-1));
  // int32 seconds end at 2038-01-19T03:14:07Z: refused, not wrapped.
  EXPECT_TRUE(ros_time_from_ns(2'147'483'647'999'999'999));
  EXPECT_FALSE(ros_time_from_ns(2'147'483'648'000'000'000));
}

TEST(RosFrames, Covariances) {
  const Covariance3 c = diagonal_covariance({0.1, 0.2, 0.3});
  const Covariance3 want{0.01, 0, 0, 0, 0.04, 0, 0, 0, 0.09};
  for (std::size_t i = 0; i < 9; ++i) EXPECT_NEAR(c[i], want[i], 1e-15) << i;
  EXPECT_EQ(diagonal_covariance({0.1, std::numeric_limits<double>::quiet_NaN(), 0.3}),
            Covariance3{});  // unknown: all zeros
  EXPECT_EQ(no_estimate_covariance()[0], -1.0);
}

TEST(RosMessages, MagneticFieldInTeslaFlu) {
  const MagContent m = mag_content(42, {20.0, 5.0, 45.0});
  EXPECT_EQ(m.stamp_ns, 42);
  EXPECT_NEAR(m.field_T.x(), 20e-6, 1e-18);
  EXPECT_NEAR(m.field_T.y(), -5e-6, 1e-18);
  EXPECT_NEAR(m.field_T.z(), -45e-6, 1e-18);
  EXPECT_EQ(m.covariance, Covariance3{});
}

fusion::AttitudeEstimate estimate(double heading, double pitch, double roll) {
  fusion::AttitudeEstimate e;
  e.valid = true;
  e.stamp_ns = 1'000'000'000;
  e.magnetic_heading_deg = heading;
  e.pitch_deg = pitch;
  e.roll_deg = roll;
  e.orientation = ned_frd(heading, pitch, roll);
  e.roll_sigma_deg = 1.0;
  e.pitch_sigma_deg = 2.0;
  e.heading_sigma_deg = 3.0;
  return e;
}

TEST(RosMessages, ImuFromEstimateAndFreshInputs) {
  ImuInputs inputs;
  inputs.set_gyro(950'000'000, {0.1, 0.2, 0.3});
  inputs.set_accel(990'000'000, {0.0, 0.0, -9.81});
  const ImuContent m = inputs.imu(estimate(90, 0, 0));
  EXPECT_EQ(m.stamp_ns, 1'000'000'000);
  expect_quaternion(m.orientation, 0, 0, 0, 1);  // facing east: ROS yaw 0
  EXPECT_NEAR(m.orientation_covariance[0], std::pow(1.0 * kDeg, 2), 1e-15);
  EXPECT_NEAR(m.orientation_covariance[4], std::pow(2.0 * kDeg, 2), 1e-15);
  EXPECT_NEAR(m.orientation_covariance[8], std::pow(3.0 * kDeg, 2), 1e-15);
  EXPECT_EQ(m.angular_velocity, Eigen::Vector3d(0.1, -0.2, -0.3));
  EXPECT_EQ(m.angular_velocity_covariance, Covariance3{});  // value known, variance not
  EXPECT_DOUBLE_EQ(m.linear_acceleration.z(), 9.81);
}

TEST(RosMessages, StaleOrMissingInputsHaveNoEstimate) {
  ImuInputs inputs({0.1});
  inputs.set_gyro(800'000'000, {0.1, 0.2, 0.3});  // 0.2 s before the estimate
  const ImuContent m = inputs.imu(estimate(0, 0, 0));
  EXPECT_EQ(m.angular_velocity_covariance[0], -1.0);
  EXPECT_TRUE(std::isnan(m.angular_velocity.x()));
  EXPECT_EQ(m.linear_acceleration_covariance[0], -1.0);  // never seen
  fusion::AttitudeEstimate invalid;
  const ImuContent n = inputs.imu(invalid);
  EXPECT_EQ(n.orientation_covariance[0], -1.0);
  EXPECT_TRUE(std::isnan(n.orientation.w()));
}

TEST(RosMessages, RawImuHasNoOrientation) {
  ImuInputs inputs;
  inputs.set_accel(5, {0.0, 1.0, -9.81});
  const ImuContent m = inputs.imu(5);
  EXPECT_EQ(m.orientation_covariance[0], -1.0);
  EXPECT_EQ(m.linear_acceleration, Eigen::Vector3d(0.0, -1.0, 9.81));
  EXPECT_EQ(m.angular_velocity_covariance[0], -1.0);
}

TEST(RosMessages, HeadingDegreesTrueWhereKnown) {
  fusion::AttitudeEstimate e = estimate(350, 5, -3);
  HeadingContent h = heading_content(e);
  EXPECT_EQ(h.roll_pitch_heading_deg, Eigen::Vector3d(-3, 5, 350));
  e.true_heading_deg = 2.5;
  EXPECT_EQ(heading_content(e).roll_pitch_heading_deg.z(), 2.5);
}

TEST(RosNames, PrimaryAndOtherSensors) {
  const auto primary = sensor_ros_names("imu0", "imu0", "imu_link");
  ASSERT_TRUE(primary);
  EXPECT_EQ(primary->topic_prefix, "rt/ecompass");
  EXPECT_EQ(primary->frame_id, "imu_link");
  const auto other = sensor_ros_names("imu0-2", "imu0", "imu_link");
  ASSERT_TRUE(other);
  EXPECT_EQ(other->topic_prefix, "rt/ecompass/imu0_2");
  EXPECT_EQ(other->frame_id, "imu0_2/imu_link");
}

TEST(RosNames, TokensFollowRos2NameRules) {
  EXPECT_EQ(ros_name_token("imu0"), "imu0");
  EXPECT_EQ(ros_name_token("left--mast.1"), "left_mast_1");
  EXPECT_EQ(ros_name_token("-x-"), "x");
  EXPECT_EQ(ros_name_token("2nd"), "sensor_2nd");
  EXPECT_FALSE(ros_name_token("--"));
}

TEST(RosNames, FrameIdChecks) {
  EXPECT_EQ(frame_id_problem("imu_link"), "");
  EXPECT_EQ(frame_id_problem("robot1/imu_link"), "");
  EXPECT_NE(frame_id_problem(""), "");
  EXPECT_NE(frame_id_problem("/imu_link"), "");
  EXPECT_NE(frame_id_problem("imu link"), "");
  EXPECT_NE(frame_id_problem(std::string(kMaxFrameIdBytes + 1, 'a')), "");
}

}  // namespace
}  // namespace ecompass::ros2
