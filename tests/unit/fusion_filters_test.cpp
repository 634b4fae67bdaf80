// AttitudeEstimator with each filter (KF, EKF, UKF) on synthetic data: convergence, wrap-around
// at north, magnetic disturbance rejection (roll/pitch never move, heading does not follow for
// the bounded time), linear acceleration, rest detection with gyro-bias estimation, NaN samples,
// mounting, interleaving, declination, gimbal, uncertainty.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <regex>
#include <string>
#include <vector>

#include "ecompass/fusion/attitude_estimator.hpp"
#include "ecompass/fusion/estimator_param_names.hpp"
#include "fusion_synthetic.hpp"

using namespace ecompass::fusion;
using namespace ecompass::fusion::test;

namespace {

constexpr std::int64_t kSecond = 1000000000;

std::string fmt_vec(const Eigen::Vector3d& v) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "%.3f %.3f %.3f", v.x(), v.y(), v.z());
  return buf;
}

struct Sim {
  explicit Sim(AttitudeEstimatorParams p, double rate_hz = 100.0) : est(p), dt(1.0 / rate_hz) {}
  AttitudeEstimator est;
  double dt;
  double t = 0.0;
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  Eigen::Vector3d body_rate = Eigen::Vector3d::Zero();  // rad/s
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_scale = Eigen::Vector3d::Zero();  // the gyro reads (1 + s) x the rate
  Eigen::Vector3d linear_accel_ned = Eigen::Vector3d::Zero();
  Eigen::Vector3d field_ned = earth_field();
  Eigen::Vector3d extra_field_body = Eigen::Vector3d::Zero();  // a magnet riding with the body
  double gyro_noise = 0.0, accel_noise = 0.0, mag_noise = 0.0;
  bool gyro = true;
  Noise noise{7};

  std::int64_t t_ns() const {
    return static_cast<std::int64_t>(std::llround(t * 1e9)) + 1700000000LL * kSecond;
  }
  // Advances dt and feeds one sample of each sensor; `each` is called with the estimate.
  void run(double seconds, const std::function<void(const AttitudeEstimate&)>& each = {}) {
    const int n = static_cast<int>(std::llround(seconds / dt));
    for (int i = 0; i < n; ++i) {
      q = (q * quaternion_exp(body_rate * dt)).normalized();
      t += dt;
      if (gyro) {
        const Eigen::Vector3d read = body_rate.cwiseProduct(Eigen::Vector3d::Ones() + gyro_scale);
        est.update_gyro(t_ns(), read + gyro_bias + noise.vec(gyro_noise));
      }
      const Eigen::Vector3d f = q.conjugate() * (linear_accel_ned + Eigen::Vector3d(0, 0, -kG));
      est.update_accel(t_ns(), f + noise.vec(accel_noise));
      est.update_mag(t_ns(), q.conjugate() * field_ned + extra_field_body + noise.vec(mag_noise));
      if (each) each(est.estimate());
    }
  }
  EulerAngles truth() const { return euler_from_quaternion(q); }
};

// A Sim with the sensor noise used throughout (gyro 0.002 rad/s, accel 0.02 m/s^2, mag 0.3 uT).
Sim noisy_sim(const AttitudeEstimatorParams& p, double rate_hz) {
  Sim s(p, rate_hz);
  s.gyro_noise = 0.002;
  s.accel_noise = 0.02;
  s.mag_noise = 0.3;
  return s;
}

AttitudeEstimatorParams params_for(FilterKind kind) {
  AttitudeEstimatorParams p;
  p.filter = kind;
  return p;
}

class FusionFilters : public ::testing::TestWithParam<FilterKind> {
 protected:
  Sim make(double rate_hz = 100.0) {
    Sim s = noisy_sim(params_for(GetParam()), rate_hz);
    s.gyro = GetParam() != FilterKind::kKf;
    return s;
  }
};

std::string kind_name(const ::testing::TestParamInfo<FilterKind>& info) {
  return std::string(to_string(info.param));
}

}  // namespace

INSTANTIATE_TEST_SUITE_P(All, FusionFilters,
                         ::testing::Values(FilterKind::kKf, FilterKind::kEkf, FilterKind::kUkf),
                         kind_name);

TEST_P(FusionFilters, ConvergesToAStaticAttitudeWithFiniteUncertainty) {
  Sim s = make();
  s.q = quaternion_from_euler(10 * kDegToRad, -20 * kDegToRad, 123 * kDegToRad);
  EXPECT_FALSE(s.est.estimate().valid);
  s.run(10.0);
  const AttitudeEstimate e = s.est.estimate();
  ASSERT_TRUE(e.valid);
  EXPECT_NEAR(e.roll_deg, 10.0, 1.0);
  EXPECT_NEAR(e.pitch_deg, -20.0, 1.0);
  EXPECT_NEAR(heading_diff_deg(e.magnetic_heading_deg, 123.0), 0.0, 1.0);
  EXPECT_LT(angle_between_deg(e.orientation, s.q), 1.5);
  EXPECT_GT(e.heading_sigma_deg, 0.0);
  // The KF's measurement densities assume hand-held linear acceleration, so its sigma is wide.
  EXPECT_LT(e.heading_sigma_deg, GetParam() == FilterKind::kKf ? 25.0 : 5.0);
  if (GetParam() != FilterKind::kKf) {
    EXPECT_EQ(e.flags & kFlagInitializing, 0u);
  }
  EXPECT_NE(e.flags & kFlagTrueHeadingInvalid, 0u);
  EXPECT_TRUE(std::isnan(e.true_heading_deg));
  EXPECT_EQ((e.flags & kFlagNoGyro) != 0, GetParam() == FilterKind::kKf);
  EXPECT_EQ(e.filter, GetParam());
}

TEST_P(FusionFilters, HeadingCrossesNorthWithoutAJump) {
  Sim s = make();
  s.q = quaternion_from_euler(0, 0, 330 * kDegToRad);
  s.run(5.0);
  s.body_rate = Eigen::Vector3d(0, 0, 10 * kDegToRad);  // turn right through north, 10 deg/s
  double previous = s.est.estimate().magnetic_heading_deg;
  double max_step = 0.0, max_error = 0.0;
  bool crossed = false;
  s.run(6.0, [&](const AttitudeEstimate& e) {
    const double step = heading_diff_deg(e.magnetic_heading_deg, previous);
    max_step = std::max(max_step, std::abs(step));
    if (previous > 300.0 && e.magnetic_heading_deg < 60.0) crossed = true;
    previous = e.magnetic_heading_deg;
    max_error =
        std::max(max_error,
                 std::abs(heading_diff_deg(e.magnetic_heading_deg, s.truth().heading * kRadToDeg)));
    EXPECT_GE(e.magnetic_heading_deg, 0.0);
    EXPECT_LT(e.magnetic_heading_deg, 360.0);
  });
  EXPECT_TRUE(crossed);
  EXPECT_LT(max_step, 1.0);  // 0.1 deg per sample expected, never a 360 jump
  EXPECT_LT(max_error, GetParam() == FilterKind::kKf ? 5.0 : 2.0);
}

TEST_P(FusionFilters, MagnetDisturbanceMovesNeitherTiltNorHeadingForTheBoundedTime) {
  Sim s = make();
  s.q = quaternion_from_euler(5 * kDegToRad, 8 * kDegToRad, 90 * kDegToRad);
  s.run(15.0);
  const AttitudeEstimate before = s.est.estimate();
  ASSERT_EQ(before.flags & kFlagMagDisturbed, 0u);
  // A magnet near the sensor: +35 uT mostly across and down; norm and dip change a lot.
  s.extra_field_body = Eigen::Vector3d(10.0, 30.0, 15.0);
  double max_tilt_change = 0.0, max_heading_error = 0.0;
  int flagged = 0, samples = 0;
  // The KF has no gyroscope to tell a magnet riding along from a new field, so it takes a field
  // that stays self-consistent for new_reference_time_s (20 s) as the new one: its magnet stays
  // for three quarters of that (a 20 s magnet made the outcome a coin toss on the noise: the
  // field was accepted on the very sample the magnet went, in 8 of 40 seeds).
  const double new_field_s = params_for(GetParam()).mag_disturbance.new_reference_time_s;
  s.run(GetParam() == FilterKind::kKf ? 0.75 * new_field_s : 20.0, [&](const AttitudeEstimate& e) {
    max_tilt_change = std::max({max_tilt_change, std::abs(e.roll_deg - before.roll_deg),
                                std::abs(e.pitch_deg - before.pitch_deg)});
    max_heading_error =
        std::max(max_heading_error, std::abs(heading_diff_deg(e.magnetic_heading_deg, 90.0)));
    flagged += (e.flags & kFlagMagDisturbed) != 0;
    ++samples;
  });
  EXPECT_LT(max_tilt_change, 0.5);
  // The magnet would pull it by tens of degrees; the KF has only its own noise.
  EXPECT_LT(max_heading_error, GetParam() == FilterKind::kKf ? 3.0 : 1.5);
  EXPECT_GT(flagged, samples * 95 / 100);
  const double sigma_during = s.est.estimate().heading_sigma_deg;
  s.extra_field_body.setZero();
  s.run(5.0);
  const AttitudeEstimate after = s.est.estimate();
  EXPECT_EQ(after.flags & kFlagMagDisturbed, 0u);
  EXPECT_NEAR(heading_diff_deg(after.magnetic_heading_deg, 90.0), 0.0, 1.5);
  if (GetParam() != FilterKind::kKf) {
    // Without magnetometer updates the heading uncertainty grows with the gyro noise only.
    EXPECT_GT(sigma_during, before.heading_sigma_deg);
    EXPECT_LT(after.heading_sigma_deg, sigma_during);
  }
}

TEST_P(FusionFilters, AMisleadingFieldNeverTiltsRollOrPitch) {
  // Detection off (norm/dip detector and heading gate): the magnetometer is used although its
  // field is wrong in direction and dip.
  AttitudeEstimatorParams p = params_for(GetParam());
  p.mag_disturbance.enabled = false;
  p.mag_heading_gate.enabled = false;
  Sim s(p);
  s.gyro = GetParam() != FilterKind::kKf;
  s.q = quaternion_from_euler(-12 * kDegToRad, 25 * kDegToRad, 40 * kDegToRad);
  s.run(10.0);
  const AttitudeEstimate before = s.est.estimate();
  // Field rotated about north by 40 deg (a dip change) and about down by 30 deg.
  s.field_ned = Eigen::AngleAxisd(30 * kDegToRad, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(40 * kDegToRad, Eigen::Vector3d::UnitY()) * earth_field();
  s.run(20.0);
  const AttitudeEstimate after = s.est.estimate();
  EXPECT_NEAR(after.roll_deg, before.roll_deg, 0.05);
  EXPECT_NEAR(after.pitch_deg, before.pitch_deg, 0.05);
  EXPECT_GT(std::abs(heading_diff_deg(after.magnetic_heading_deg, before.magnetic_heading_deg)),
            10.0);
}

TEST_P(FusionFilters, RejectionIsBoundedInTime) {
  AttitudeEstimatorParams p = params_for(GetParam());
  p.mag_disturbance.max_rejection_time_s = 5.0;
  // The field also turns in heading, which the heading gate rejects: bounded the same.
  p.mag_heading_gate.max_rejection_time_s = 5.0;
  p.mag_disturbance.new_reference_time_s = 1000.0;  // isolate the time bound
  p.mag_disturbance.new_reference_first_time_s = 1000.0;
  Sim s(p);
  s.gyro = GetParam() != FilterKind::kKf;
  s.q = quaternion_from_euler(0, 0, 200 * kDegToRad);
  s.run(10.0);
  s.field_ned = 1.5 * (Eigen::AngleAxisd(25 * kDegToRad, Eigen::Vector3d::UnitZ()) * earth_field());
  s.run(4.0);
  EXPECT_NEAR(heading_diff_deg(s.est.estimate().magnetic_heading_deg, 200.0), 0.0, 0.5);
  s.run(60.0);
  const AttitudeEstimate e = s.est.estimate();
  EXPECT_NE(e.flags & kFlagMagDisturbed, 0u);
  // Past the bound the (de-weighted) magnetometer is followed: the field now points 25 deg east,
  // so the magnetic heading moves toward 175 deg.
  EXPECT_LT(heading_diff_deg(e.magnetic_heading_deg, 200.0), -8.0);
  EXPECT_GT(heading_diff_deg(e.magnetic_heading_deg, 175.0), -1.0);
}

TEST_P(FusionFilters, IronThatTurnsTheFieldButKeepsItsStrengthAndDipIsRejected) {
  // Iron alongside: the field turns 12 deg about the vertical, |B| and dip unchanged, so the
  // norm/dip detector passes it. EKF/UKF: the heading gate rejects it (the gyro says the sensor
  // did not turn), flags it, and uses the field again once it is back. The KF has no gyroscope
  // to tell the two apart: it follows the field.
  Sim s = make();
  s.q = quaternion_from_euler(3 * kDegToRad, -4 * kDegToRad, 60 * kDegToRad);
  s.run(30.0);
  ASSERT_EQ(s.est.estimate().flags & kFlagMagDisturbed, 0u);
  s.field_ned = Eigen::AngleAxisd(12 * kDegToRad, Eigen::Vector3d::UnitZ()) * earth_field();
  double max_error = 0.0;
  int flagged = 0, samples = 0;
  s.run(20.0, [&](const AttitudeEstimate& e) {
    max_error = std::max(max_error, std::abs(heading_diff_deg(e.magnetic_heading_deg, 60.0)));
    flagged += (e.flags & kFlagMagDisturbed) != 0;
    ++samples;
  });
  if (GetParam() == FilterKind::kKf) {
    EXPECT_GT(max_error, 6.0);  // followed toward 48 deg
    return;
  }
  // Without the gate the EKF moves ~1.5 deg in 20 s toward the iron's heading; with it, the
  // low-passed innovation passes the 2.5 deg allowance within ~0.4 s.
  EXPECT_LT(max_error, 0.5);
  EXPECT_GT(flagged, samples * 9 / 10);
  s.field_ned = earth_field();
  s.run(5.0);
  const AttitudeEstimate back = s.est.estimate();
  EXPECT_EQ(back.flags & kFlagMagDisturbed, 0u);
  EXPECT_NEAR(heading_diff_deg(back.magnetic_heading_deg, 60.0), 0.0, 0.5);
}

TEST_P(FusionFilters, ATurnThroughAStrongerFieldIsFollowed) {
  // The field grows by 40 % (flagged as disturbed) while the sensor turns level at 30 deg/s.
  // (A level turn that starts inside a disturbance looks like rest to the KF: not covered.)
  // EKF/UKF reject the magnetometer and turn with the gyro; the KF has no other heading source,
  // so it de-weights the field instead of freezing the heading.
  Sim s = make();
  s.q = quaternion_from_euler(0, 0, 10 * kDegToRad);
  s.run(25.0);  // past the detector's start-up window (quick acceptance of a new field)
  s.body_rate = Eigen::Vector3d(0, 0, 30 * kDegToRad);
  s.run(2.0);  // the KF takes up the turn rate
  s.field_ned = 1.4 * earth_field();
  int flagged = 0, samples = 0;
  double max_error = 0.0;
  s.run(6.0, [&](const AttitudeEstimate& e) {
    flagged += (e.flags & kFlagMagDisturbed) != 0;
    ++samples;
    max_error =
        std::max(max_error,
                 std::abs(heading_diff_deg(e.magnetic_heading_deg, s.truth().heading * kRadToDeg)));
  });
  EXPECT_GT(flagged, samples * 9 / 10);
  // A frozen KF heading would be 180 deg behind by now; tracking lags by a few degrees.
  EXPECT_LT(max_error, GetParam() == FilterKind::kKf ? 8.0 : 2.0);
}

TEST_P(FusionFilters, LinearAccelerationIsDeWeightedAndFlagged) {
  Sim s = make();
  s.q = quaternion_from_euler(0, 0, 30 * kDegToRad);
  s.run(10.0);
  // 0.4 g forward for 2 s. The KF (no gyroscope) sees linear acceleration only in |f|: 0.4 g
  // forward makes |f| 0.78 m/s^2 above g, past its 0.5 m/s^2 tolerance on every sample (0.3 g
  // made it 0.45, flagged only by a noise outlier: in 18 of 40 seeds never).
  s.linear_accel_ned = Eigen::Vector3d(4.0, 0.0, 0.0);
  bool flagged = false;
  double max_pitch = 0.0;
  s.run(2.0, [&](const AttitudeEstimate& e) {
    flagged |= (e.flags & kFlagAccelDisturbed) != 0;
    max_pitch = std::max(max_pitch, std::abs(e.pitch_deg));
  });
  EXPECT_TRUE(flagged);
  // The raw accelerometer tilt would be atan(4 / 9.8) = 22 deg; with the gyroscope the filter
  // holds the tilt (the KF, without one, can only smooth).
  if (GetParam() != FilterKind::kKf) {
    EXPECT_LT(max_pitch, 6.0);
  }
  s.linear_accel_ned.setZero();
  s.run(10.0);
  EXPECT_EQ(s.est.estimate().flags & kFlagAccelDisturbed, 0u);
  EXPECT_NEAR(s.est.estimate().pitch_deg, 0.0, 1.0);
}

TEST_P(FusionFilters, NanSamplesArePredictedOverAndFlagged) {
  Sim s = make();
  s.q = quaternion_from_euler(0, 0, 60 * kDegToRad);
  s.run(5.0);
  const std::int64_t t = s.t_ns() + 10000000;
  if (s.gyro) s.est.update_gyro(t, Eigen::Vector3d(std::numeric_limits<double>::quiet_NaN(), 0, 0));
  s.est.update_accel(t, Eigen::Vector3d(std::numeric_limits<double>::quiet_NaN(),
                                        std::numeric_limits<double>::quiet_NaN(),
                                        std::numeric_limits<double>::quiet_NaN()));
  s.est.update_mag(t, Eigen::Vector3d(1.0, std::numeric_limits<double>::quiet_NaN(), 0.0));
  AttitudeEstimate e = s.est.estimate();
  EXPECT_NE(e.flags & kFlagSampleSkipped, 0u);
  EXPECT_TRUE(e.valid);
  EXPECT_TRUE(e.orientation.coeffs().allFinite());
  EXPECT_EQ(e.stamp_ns, t);
  EXPECT_EQ(s.est.skipped_samples(), s.gyro ? 3u : 2u);
  s.t += 0.01;
  s.run(1.0);
  e = s.est.estimate();
  EXPECT_EQ(e.flags & kFlagSampleSkipped, 0u);
  EXPECT_NEAR(heading_diff_deg(e.magnetic_heading_deg, 60.0), 0.0, 1.0);
}

TEST_P(FusionFilters, MountingRotationMapsSensorAxesToTheBody) {
  // Sensor mounted turned 90 deg right about down and upside down (180 about forward).
  const Eigen::Matrix3d body_to_sensor = (Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitX()) *
                                          Eigen::AngleAxisd(0.5 * kPi, Eigen::Vector3d::UnitZ()))
                                             .toRotationMatrix();
  AttitudeEstimatorParams p = params_for(GetParam());
  p.sensor_to_body = body_to_sensor.transpose();
  AttitudeEstimator est(p);
  const Eigen::Quaterniond q =
      quaternion_from_euler(15 * kDegToRad, -10 * kDegToRad, 250 * kDegToRad);
  for (int i = 1; i <= 500; ++i) {
    const std::int64_t t = i * 10000000LL;
    if (GetParam() != FilterKind::kKf) est.update_gyro(t, Eigen::Vector3d::Zero());
    est.update_accel(t, body_to_sensor * accel_at(q));
    est.update_mag(t, body_to_sensor * mag_at(q));
  }
  const AttitudeEstimate e = est.estimate();
  EXPECT_NEAR(e.roll_deg, 15.0, 0.2);
  EXPECT_NEAR(e.pitch_deg, -10.0, 0.2);
  EXPECT_NEAR(heading_diff_deg(e.magnetic_heading_deg, 250.0), 0.0, 0.2);
}

TEST_P(FusionFilters, DeclinationGivesTrueHeadingAndTrueNorthQuaternion) {
  Sim s = make();
  s.q = quaternion_from_euler(0, 0, 350 * kDegToRad);
  s.est.set_declination_deg(15.0);
  s.run(5.0);
  const AttitudeEstimate e = s.est.estimate();
  EXPECT_EQ(e.flags & kFlagTrueHeadingInvalid, 0u);
  EXPECT_NEAR(heading_diff_deg(e.true_heading_deg, 5.0), 0.0, 1.0);
  EXPECT_NEAR(heading_diff_deg(euler_from_quaternion(e.orientation).heading * kRadToDeg, 5.0), 0.0,
              1.0);
  EXPECT_NEAR(
      heading_diff_deg(euler_from_quaternion(e.orientation_magnetic).heading * kRadToDeg, 350.0),
      0.0, 1.0);
  EXPECT_DOUBLE_EQ(e.declination_deg, 15.0);
}

TEST_P(FusionFilters, NearVerticalIsFlaggedAndStaysFinite) {
  Sim s = make();
  s.q = quaternion_from_euler(0, 88 * kDegToRad, 100 * kDegToRad);
  s.run(5.0);
  const AttitudeEstimate e = s.est.estimate();
  EXPECT_NE(e.flags & kFlagGimbal, 0u);
  EXPECT_TRUE(e.orientation.coeffs().allFinite());
  EXPECT_TRUE(std::isfinite(e.magnetic_heading_deg));
  EXPECT_NEAR(e.pitch_deg, 88.0, 1.0);
  // The orientation itself is well defined even where the Euler split is not.
  EXPECT_LT(angle_between_deg(e.orientation, s.q), 3.0);
}

// ---- gyroscope-only behaviour (EKF and UKF) ----

class FusionGyroFilters : public ::testing::TestWithParam<FilterKind> {};
INSTANTIATE_TEST_SUITE_P(Quaternion, FusionGyroFilters,
                         ::testing::Values(FilterKind::kEkf, FilterKind::kUkf), kind_name);

TEST_P(FusionGyroFilters, RestDetectionEstimatesTheGyroBias) {
  Sim s(params_for(GetParam()), 200.0);
  s.gyro_bias = Eigen::Vector3d(0.010, -0.020, 0.015);  // rad/s, 0.6 .. 1.1 deg/s
  s.gyro_noise = 0.003;
  s.accel_noise = 0.03;
  s.mag_noise = 0.3;
  s.q = quaternion_from_euler(3 * kDegToRad, -4 * kDegToRad, 10 * kDegToRad);
  bool rest_seen = false;
  s.run(20.0, [&](const AttitudeEstimate& e) { rest_seen |= (e.flags & kFlagAtRest) != 0; });
  EXPECT_TRUE(rest_seen);
  AttitudeEstimate e = s.est.estimate();
  EXPECT_NE(e.flags & kFlagAtRest, 0u);
  EXPECT_LT((e.gyro_bias_radps - s.gyro_bias).norm(), 0.001) << e.gyro_bias_radps.transpose();
  // Moving: no longer at rest.
  s.body_rate = Eigen::Vector3d(0.2, 0.0, 0.5);
  s.run(1.0);
  EXPECT_EQ(s.est.estimate().flags & kFlagAtRest, 0u);
}

// The magnetometer's heading density (0.3 rad*sqrt(s)) models slow errors; without the
// alignment ramp the heading sigma needs ~10 s of samples to fall below the 5 deg that clears
// HEADING_FLAG_INITIALIZING. With it, a module switched on while turning converges in a couple
// of seconds, and the sigma it reports from then on covers the actual error.
TEST_P(FusionGyroFilters, InitialAlignmentConvergesWithinSecondsWithAnHonestSigma) {
  const auto first_converged_s = [](AttitudeEstimatorParams p, double& worst_error_sigmas) {
    Sim s = noisy_sim(p, 100.0);
    s.q = quaternion_from_euler(5 * kDegToRad, -8 * kDegToRad, 250 * kDegToRad);
    s.body_rate = Eigen::Vector3d(0.0, 0.0, 0.3);  // turning at 17 deg/s
    double converged = -1.0;
    worst_error_sigmas = 0.0;
    s.run(12.0, [&](const AttitudeEstimate& e) {
      if (converged < 0.0 && e.valid && !(e.flags & kFlagInitializing)) converged = s.t;
      if (converged < 0.0) return;
      const double err =
          std::abs(heading_diff_deg(e.magnetic_heading_deg, s.truth().heading * kRadToDeg));
      worst_error_sigmas = std::max(worst_error_sigmas, err / e.heading_sigma_deg);
    });
    return converged;
  };
  AttitudeEstimatorParams p = params_for(GetParam());
  double worst = 0.0;
  const double with_ramp = first_converged_s(p, worst);
  EXPECT_GT(with_ramp, 0.0);
  EXPECT_LT(with_ramp, 3.0);
  EXPECT_LT(worst, 3.0) << "heading error beyond 3 sigma after convergence";
  p.noise.mag_alignment_noise_density = p.noise.mag_heading_noise_density;  // ramp off
  double worst_off = 0.0;
  const double without = first_converged_s(p, worst_off);
  std::printf("%s: converged after %.2f s (ramp off: %.2f s), worst error %.2f sigma\n",
              std::string(to_string(GetParam())).c_str(), with_ramp, without, worst);
  EXPECT_TRUE(without < 0.0 || without > 6.0) << "converged at " << without << " s without ramp";
}

TEST_P(FusionGyroFilters, TracksRotationWithAnyInterleavingOfSensors) {
  AttitudeEstimatorParams p = params_for(GetParam());
  AttitudeEstimator est(p);
  // Gyro at 200 Hz, accelerometer at 100 Hz offset by 3 ms, magnetometer at 50 Hz offset by 7 ms.
  const Eigen::Vector3d rate(0.3, -0.2, 0.6);
  auto attitude = [&](double t) {
    const Eigen::Quaterniond q0 = quaternion_from_euler(0.1, 0.2, 1.0);
    return (q0 * quaternion_exp(rate * std::max(0.0, t - 2.0))).normalized();
  };
  struct Ev {
    std::int64_t t;
    int sensor;
  };
  std::vector<Ev> events;
  for (std::int64_t t = 0; t < 8 * kSecond; t += 5000000) events.push_back({t, 0});
  for (std::int64_t t = 3000000; t < 8 * kSecond; t += 10000000) events.push_back({t, 1});
  for (std::int64_t t = 7000000; t < 8 * kSecond; t += 20000000) events.push_back({t, 2});
  std::stable_sort(events.begin(), events.end(),
                   [](const Ev& a, const Ev& b) { return a.t < b.t; });
  double max_error = 0.0;
  for (const Ev& ev : events) {
    const double t = static_cast<double>(ev.t) * 1e-9;
    const Eigen::Quaterniond q = attitude(t);
    if (ev.sensor == 0) est.update_gyro(ev.t, t >= 2.0 ? rate : Eigen::Vector3d::Zero());
    if (ev.sensor == 1) est.update_accel(ev.t, accel_at(q));
    if (ev.sensor == 2) est.update_mag(ev.t, mag_at(q));
    if (t > 3.0) max_error = std::max(max_error, angle_between_deg(est.estimate().orientation, q));
  }
  EXPECT_LT(max_error, 1.0);
  EXPECT_EQ(est.out_of_order_samples(), 0u);
}

// A gyro reading 1 % high about the axis it turns about drifts the heading by 3.6 deg a turn.
// Turns of one way at 3 rad/s, each followed by rest (as BROAD trial 28's 23 turns): the scale
// is learned from the heading the field gives at rest, and the heading error at the end of the
// last turns is a fraction of what it is with the estimator off.
TEST_P(FusionGyroFilters, AGyroScaleErrorIsLearnedFromTheFieldBetweenTurns) {
  const auto run = [](AttitudeEstimatorParams p, AttitudeEstimate& last) {
    Sim s = noisy_sim(p, 200.0);
    s.gyro_scale = Eigen::Vector3d(0.0, 0.0, 0.01);
    s.q = quaternion_from_euler(2 * kDegToRad, -3 * kDegToRad, 30 * kDegToRad);
    s.run(5.0);
    double worst_late = 0.0;
    for (int turn = 0; turn < 12; ++turn) {
      s.body_rate = Eigen::Vector3d(0.0, 0.0, 3.0);
      s.run(2.0 * kPi / 3.0);  // one turn
      s.body_rate.setZero();
      const double err = std::abs(
          heading_diff_deg(s.est.estimate().magnetic_heading_deg, s.truth().heading * kRadToDeg));
      if (turn >= 9) worst_late = std::max(worst_late, err);
      s.run(4.0);
    }
    last = s.est.estimate();
    return worst_late;
  };
  AttitudeEstimatorParams p = params_for(GetParam());
  AttitudeEstimate with, without;
  const double err_with = run(p, with);
  p.gyro_scale.initial_sigma = 0.0;
  const double err_without = run(p, without);
  std::printf(
      "%s: heading error after the last turns %.2f deg (estimator off: %.2f), scale %s %%\n",
      std::string(to_string(GetParam())).c_str(), err_with, err_without,
      fmt_vec(100.0 * with.gyro_scale).c_str());
  EXPECT_GT(err_without, 2.0);
  EXPECT_LT(err_with, 0.4 * err_without);
  EXPECT_NEAR(with.gyro_scale.z(), 0.01, 0.003);
  EXPECT_LT(std::abs(with.gyro_scale.x()) + std::abs(with.gyro_scale.y()), 0.003);
  EXPECT_EQ(without.gyro_scale, Eigen::Vector3d::Zero());
}

TEST_P(FusionGyroFilters, WithoutGyroSamplesItIsFlagged) {
  Sim s(params_for(GetParam()));
  s.gyro = false;
  s.q = quaternion_from_euler(0, 0, 45 * kDegToRad);
  s.run(3.0);
  const AttitudeEstimate e = s.est.estimate();
  EXPECT_NE(e.flags & kFlagNoGyro, 0u);
  EXPECT_NEAR(heading_diff_deg(e.magnetic_heading_deg, 45.0), 0.0, 1.0);
}

// A run through every branch a parameter can act in: rest (bias), turning while accelerating
// (the accelerometer gates), a magnet riding along (the disturbance detector and heading gate)
// and rest again. Returns every estimate's angles and sigmas, to compare runs exactly.
std::vector<double> exercise(const AttitudeEstimatorParams& p) {
  Sim s = noisy_sim(p, 100.0);
  s.gyro = p.filter != FilterKind::kKf;
  s.q = quaternion_from_euler(3 * kDegToRad, -4 * kDegToRad, 20 * kDegToRad);
  std::vector<double> out;
  const auto keep = [&](const AttitudeEstimate& e) {
    out.insert(out.end(), {e.magnetic_heading_deg, e.roll_deg, e.pitch_deg, e.heading_sigma_deg,
                           static_cast<double>(e.flags)});
  };
  s.run(4.0, keep);
  s.body_rate = Eigen::Vector3d(0.2, -0.1, 1.5);
  s.linear_accel_ned = Eigen::Vector3d(3.0, 1.0, 0.0);
  s.run(4.0, keep);
  s.body_rate.setZero();
  s.linear_accel_ned.setZero();
  s.extra_field_body = Eigen::Vector3d(5.0, 20.0, 10.0);
  s.run(6.0, keep);
  s.extra_field_body.setZero();
  s.run(3.0, keep);
  return out;
}

// A value of the parameter other than its default, inside its range.
double other_value(const EstimatorParamInfo& info) {
  const double v = info.default_value > 0.0 ? 2.0 * info.default_value : 1.0;
  return v <= info.hi ? v : 0.5 * info.default_value;
}

// `--param` refuses a parameter the chosen filter does not read (it would change nothing), so
// the table's FILTERS column must be right: a parameter listed as not read by a filter changes
// nothing in that filter's output, bit for bit, whatever its value; one it reads is accepted.
TEST(FusionEstimator, AParameterIsRefusedExactlyWhereTheFilterDoesNotReadIt) {
  for (FilterKind kind : {FilterKind::kKf, FilterKind::kEkf, FilterKind::kUkf}) {
    const std::string name(to_string(kind));
    const std::vector<double> baseline = exercise(params_for(kind));
    int unread = 0;
    for (const EstimatorParamInfo& info : estimator_param_table()) {
      const double value = other_value(info);
      AttitudeEstimatorParams p = params_for(kind);
      const std::string err = set_estimator_param(p, info.name, value);
      const bool reads = ("," + info.filters + ",").find("," + name + ",") != std::string::npos;
      if (reads) {
        EXPECT_EQ(err, "") << info.name << " for " << name;
        continue;
      }
      ++unread;
      EXPECT_NE(err.find("not by " + name), std::string::npos) << info.name << ": " << err;
      // Set it through a filter that reads it, then run the one that does not.
      AttitudeEstimatorParams q =
          params_for(kind == FilterKind::kKf ? FilterKind::kEkf : FilterKind::kKf);
      ASSERT_EQ(set_estimator_param(q, info.name, value), "") << info.name;
      q.filter = kind;
      EXPECT_EQ(exercise(q), baseline) << info.name << " = " << value << " changed " << name;
    }
    // The KF reads 10 of the 37, the EKF and UKF all but the KF's 3.
    EXPECT_EQ(unread, kind == FilterKind::kKf ? 27 : 3) << name;
  }
  // And the filters read what they are said to: each one's own noise term moves its output.
  for (const auto& [kind, param] : {std::pair{FilterKind::kKf, "kf_heading_noise_density"},
                                    std::pair{FilterKind::kEkf, "mag_heading_noise_density"},
                                    std::pair{FilterKind::kUkf, "accel_direction_noise_density"}}) {
    AttitudeEstimatorParams p = params_for(kind);
    for (const EstimatorParamInfo& info : estimator_param_table())
      if (info.name == param) ASSERT_EQ(set_estimator_param(p, param, other_value(info)), "");
    EXPECT_NE(exercise(p), exercise(params_for(kind))) << param;
  }
}

TEST(FusionEstimator, FilterNamesRoundTrip) {
  for (FilterKind k : {FilterKind::kKf, FilterKind::kEkf, FilterKind::kUkf})
    EXPECT_EQ(parse_filter_kind(to_string(k)), k);
  EXPECT_FALSE(parse_filter_kind("madgwick").has_value());
}

TEST(FusionEstimator, FlagValuesMatchTheIdl) {
  // idl/ecompass.idl HEADING_FLAG_*: the component passes the flags through unchanged.
  std::ifstream idl(std::string(ECOMPASS_SOURCE_DIR) + "/idl/ecompass.idl");
  ASSERT_TRUE(idl.good());
  const std::map<std::string, std::uint32_t> ours = {
      {"INITIALIZING", kFlagInitializing},
      {"MAG_DISTURBED", kFlagMagDisturbed},
      {"ACCEL_DISTURBED", kFlagAccelDisturbed},
      {"AT_REST", kFlagAtRest},
      {"UNCALIBRATED", kFlagUncalibrated},
      {"STALE_INPUT", kFlagStaleInput},
      {"GIMBAL", kFlagGimbal},
      {"SAMPLE_SKIPPED", kFlagSampleSkipped},
      {"NO_GYRO", kFlagNoGyro},
      {"TRUE_HEADING_INVALID", kFlagTrueHeadingInvalid}};
  const std::regex re(R"(const\s+unsigned\s+long\s+HEADING_FLAG_(\w+)\s*=\s*(0x[0-9A-Fa-f]+))");
  std::string line;
  std::size_t seen = 0;
  while (std::getline(idl, line)) {
    std::smatch m;
    if (!std::regex_search(line, m, re)) continue;
    ++seen;
    const auto it = ours.find(m[1].str());
    ASSERT_NE(it, ours.end()) << "IDL flag without a fusion constant: " << m[1].str();
    EXPECT_EQ(it->second, static_cast<std::uint32_t>(std::stoul(m[2].str(), nullptr, 16)))
        << m[1].str();
  }
  EXPECT_EQ(seen, ours.size());
}
