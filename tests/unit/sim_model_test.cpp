// Physical model of the simulator: trajectories, Earth field, sensor errors, sample timing.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "ecompass/sim/rate_profile.hpp"
#include "ecompass/sim/sample_generator.hpp"
#include "ecompass/sim/trajectory.hpp"

namespace ecompass::sim {
namespace {

constexpr double kDeg = M_PI / 180.0;

SimParams params_for(Scenario scenario, double duration_s) {
  SimParams p;
  p.trajectory.scenario = scenario;
  p.trajectory.duration_s = duration_s;
  return p;
}

// Body rate from the quaternion derivative: omega = 2 vec(q* dq/dt), central difference.
Eigen::Vector3d rate_from_quaternion(const Trajectory& traj, double t, double h) {
  Eigen::Quaterniond q0 = traj.state(t - h).q_nb, q1 = traj.state(t + h).q_nb;
  const Eigen::Quaterniond q = traj.state(t).q_nb;
  if (q0.dot(q) < 0) q0.coeffs() = -q0.coeffs();
  if (q1.dot(q) < 0) q1.coeffs() = -q1.coeffs();
  Eigen::Quaterniond dq;
  dq.coeffs() = (q1.coeffs() - q0.coeffs()) / (2.0 * h);
  return 2.0 * (q.conjugate() * dq).vec();
}

TEST(SimRateProfile, DerivativesAndIntegralAreConsistent) {
  RateProfile p(1.0);
  p.blend_to(3.0, 2.0);
  p.hold(1.0);
  p.blend_to(-1.0, 0.5);
  EXPECT_DOUBLE_EQ(p.value(-1.0), 1.0);
  EXPECT_DOUBLE_EQ(p.value(10.0), -1.0);
  EXPECT_NEAR(p.value(2.5), 3.0, 1e-12);
  const double h = 1e-5;
  double numeric_integral = 0.0;
  const double dt = 1e-4;
  for (double t = 0.0; t < 4.0; t += dt) {
    numeric_integral += p.value(t + 0.5 * dt) * dt;  // midpoint rule
    if (t > h && std::fmod(t, 0.37) < dt) {
      EXPECT_NEAR(p.derivative(t), (p.value(t + h) - p.value(t - h)) / (2 * h), 1e-5) << t;
      EXPECT_NEAR(p.second_derivative(t), (p.derivative(t + h) - p.derivative(t - h)) / (2 * h),
                  1e-3)
          << t;
    }
  }
  EXPECT_NEAR(p.integral(4.0), numeric_integral, 1e-6);
}

class SimEveryScenario : public ::testing::TestWithParam<Scenario> {};

TEST_P(SimEveryScenario, UnitQuaternionAndRateMatchesOrientationDerivative) {
  TrajectoryParams tp;
  tp.scenario = GetParam();
  tp.duration_s = 120.0;
  const auto traj = make_trajectory(tp);
  double worst = 0.0;
  for (double t = 0.013; t < tp.duration_s; t += 0.25) {
    const TrajectoryState s = traj->state(t);
    ASSERT_NEAR(s.q_nb.norm(), 1.0, 1e-12) << "t=" << t;
    const Eigen::Vector3d numeric = rate_from_quaternion(*traj, t, 1e-6);
    worst = std::max(worst, (numeric - s.omega_b).norm());
    ASSERT_LT((numeric - s.omega_b).norm(), 1e-4 + 1e-4 * s.omega_b.norm())
        << scenario_name(GetParam()) << " t=" << t << " analytic " << s.omega_b.transpose()
        << " numeric " << numeric.transpose();
  }
  RecordProperty("worst_rate_error_rad_s", std::to_string(worst));
}

TEST_P(SimEveryScenario, StartsAtRestAndNameRoundTrips) {
  TrajectoryParams tp;
  tp.scenario = GetParam();
  tp.initial_heading_deg = 30.0;
  const auto traj = make_trajectory(tp);
  const TrajectoryState s = traj->state(0.0);
  EXPECT_LT(s.omega_b.norm(), 1e-9);
  EXPECT_LT(s.accel_n.norm(), 1e-9);
  EXPECT_NEAR(s.yaw, 30.0 * kDeg, 1e-12);
  EXPECT_EQ(parse_scenario(scenario_name(GetParam())), GetParam());
}

INSTANTIATE_TEST_SUITE_P(All, SimEveryScenario,
                         ::testing::Values(Scenario::kStatic, Scenario::kTumble,
                                           Scenario::kTurntable, Scenario::kDrive, Scenario::kDemo,
                                           Scenario::kVehicle),
                         [](const auto& param_info) {
                           return std::string(scenario_name(param_info.param));
                         });

TEST(SimTrajectory, RatesStayPlausibleForAnyDuration) {
  // Short scenarios leave motions out rather than speeding them up beyond the module's range
  // (+-2000 deg/s) or a hand's ability.
  for (Scenario scenario : {Scenario::kTumble, Scenario::kTurntable, Scenario::kDrive,
                            Scenario::kDemo, Scenario::kVehicle}) {
    for (double duration : {0.3, 1.0, 2.0, 5.0, 12.0, 35.0, 80.0}) {
      TrajectoryParams tp;
      tp.scenario = scenario;
      tp.duration_s = duration;
      const auto traj = make_trajectory(tp);
      double worst = 0.0;
      for (double t = 0.0; t <= duration; t += 0.01) {
        worst = std::max(worst, traj->state(t).omega_b.norm());
      }
      EXPECT_LT(worst / kDeg, 400.0) << scenario_name(scenario) << " " << duration << " s";
    }
  }
}

TEST(SimTrajectory, UnknownScenarioNameIsRejected) {
  EXPECT_FALSE(parse_scenario("spin").has_value());
  EXPECT_EQ(scenario_names().size(), 6u);
  TrajectoryParams tp;
  tp.duration_s = -1.0;
  EXPECT_THROW(make_trajectory(tp), std::invalid_argument);
}

TEST(SimTruth, LevelStaticModuleMeasuresMinusGravityAndHeading) {
  SimParams p = params_for(Scenario::kStatic, 2.0);
  p.trajectory.initial_heading_deg = 123.0;
  p.field.declination_deg = 4.0;
  const SampleGenerator gen(p);
  const TruthSample truth = gen.truth(1.0);
  EXPECT_NEAR((truth.specific_force_body - Eigen::Vector3d(0, 0, -9.80665)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(truth.heading_deg, 123.0, 1e-9);
  EXPECT_NEAR(truth.magnetic_heading_deg, 119.0, 1e-9);
  EXPECT_NEAR(truth.pitch_deg, 0.0, 1e-12);
  EXPECT_NEAR(truth.roll_deg, 0.0, 1e-12);
  // The heading a compass would compute from the ideal body field (DESIGN.md formula, level):
  // atan2(-my, mx) is the magnetic heading.
  const double mag_heading = std::atan2(-truth.field_body.y(), truth.field_body.x()) / kDeg;
  EXPECT_NEAR(std::remainder(mag_heading - 119.0, 360.0), 0.0, 1e-9);
}

TEST(SimTruth, TiltedStaticModuleMeasuresRotatedGravity) {
  SimParams p = params_for(Scenario::kStatic, 1.0);
  p.trajectory.static_pitch_deg = 20.0;
  p.trajectory.static_roll_deg = -35.0;
  const SampleGenerator gen(p);
  const Eigen::Vector3d f = gen.truth(0.5).specific_force_body;
  // Roll and pitch from the accelerometer (the paper's tilt formulas, atan2 form).
  const double roll = std::atan2(-f.y(), -f.z());
  const double pitch = std::atan2(f.x(), std::hypot(f.y(), f.z()));
  EXPECT_NEAR(roll / kDeg, -35.0, 1e-9);
  EXPECT_NEAR(pitch / kDeg, 20.0, 1e-9);
}

TEST(SimField, StrengthAndDipAsConfiguredInTruth) {
  for (const auto& [strength, dip, decl] : std::vector<std::tuple<double, double, double>>{
           {50.0, 60.0, 0.0}, {25.0, -70.0, 10.0}, {65.0, 5.0, -170.0}}) {
    SimParams p = params_for(Scenario::kTurntable, 20.0);
    p.field = {strength, dip, decl};
    const SampleGenerator gen(p);
    for (double t = 0.0; t < 20.0; t += 1.3) {
      const TruthSample truth = gen.truth(t);
      EXPECT_NEAR(truth.field_ned.norm(), strength, 1e-9);
      EXPECT_NEAR(truth.field_body.norm(), strength, 1e-9);
      EXPECT_NEAR(std::asin(truth.field_ned.z() / strength) / kDeg, dip, 1e-9);
      EXPECT_NEAR(std::atan2(truth.field_ned.y(), truth.field_ned.x()) / kDeg, decl, 1e-9);
      // Dip seen by the module: angle of the body field below the plane normal to gravity.
      const Eigen::Vector3d down = -truth.specific_force_body.normalized();
      EXPECT_NEAR(std::asin(truth.field_body.dot(down) / strength) / kDeg, dip, 1e-9);
    }
  }
  EXPECT_THROW(earth_field_ned({50.0, 95.0, 0.0}), std::invalid_argument);
  EXPECT_THROW(earth_field_ned({0.0, 60.0, 0.0}), std::invalid_argument);
}

TEST(SimField, DisturbanceAddsToTheFieldOnlyWhileActive) {
  SimParams p = params_for(Scenario::kStatic, 4.0);
  p.disturbances.push_back({1.0, 2.0, Eigen::Vector3d(0.0, 0.0, 20.0)});
  const SampleGenerator gen(p);
  const double earth = p.field.strength_ut;
  EXPECT_NEAR(gen.truth(0.5).field_body.norm(), earth, 1e-9);
  EXPECT_NEAR(gen.truth(3.5).field_body.norm(), earth, 1e-9);
  const TruthSample mid = gen.truth(2.0);
  EXPECT_NEAR((mid.disturbance_ned - Eigen::Vector3d(0, 0, 20)).norm(), 0.0, 1e-9);
  EXPECT_NEAR((mid.field_body - (mid.field_ned + mid.disturbance_ned)).norm(), 0.0, 1e-9);  // level
  EXPECT_NEAR(mid.field_ned.norm(), earth, 1e-9);  // the Earth field itself is unchanged
  p.disturbances.front().duration_s = 0.0;
  EXPECT_THROW(SampleGenerator{p}, std::invalid_argument);
}

std::vector<SensorSample> all_samples(const SimParams& p) {
  SampleGenerator gen(p);
  std::vector<SensorSample> out;
  while (auto s = gen.next_sample()) out.push_back(*s);
  return out;
}

TEST(SimSamples, RatesTimeOrderAndStamps) {
  SimParams p = params_for(Scenario::kTumble, 2.0);
  p.start_ns = 1'700'000'000'000'000'000;
  p.mag_rate_hz = 100.0;
  p.accel_rate_hz = 200.0;
  p.gyro_rate_hz = 400.0;
  const auto samples = all_samples(p);
  int count[3] = {0, 0, 0};
  std::int64_t last = p.start_ns;
  for (const auto& s : samples) {
    const int k = static_cast<int>(s.kind);
    ASSERT_GE(s.stamp_ns, last);
    last = s.stamp_ns;
    EXPECT_EQ(s.index, static_cast<std::uint64_t>(count[k]));
    EXPECT_EQ(s.stamp_ns - p.start_ns,
              static_cast<std::int64_t>(s.index) * SampleGenerator(p).period_ns(s.kind));
    ++count[k];
  }
  EXPECT_EQ(count[0], 400);
  EXPECT_EQ(count[1], 800);
  EXPECT_EQ(count[2], 200);
  EXPECT_EQ(samples.front().kind, SensorKind::kAccel);  // ties: accel, gyro, mag
}

// `ecompass sim` and `reader --sim` take their rates from one rule (the reader's gyroscope
// stayed at 200 Hz when only --accel-rate was given, where `sim` followed the accelerometer).
TEST(SimSamples, UnsetRatesAreTheReferenceModules) {
  SimParams p;
  set_sample_rates(p, {}, false);
  EXPECT_EQ(p.accel_rate_hz, 200.0);
  EXPECT_EQ(p.gyro_rate_hz, 200.0);
  EXPECT_EQ(p.mag_rate_hz, 100.0);
  set_sample_rates(p, {500.0, std::nullopt, std::nullopt}, false);
  EXPECT_EQ(p.gyro_rate_hz, 500.0);
  EXPECT_EQ(p.mag_rate_hz, 100.0);
  set_sample_rates(p, {500.0, std::nullopt, std::nullopt}, true);  // FD: one frame, one rate
  EXPECT_EQ(p.mag_rate_hz, 500.0);
  set_sample_rates(p, {500.0, 250.0, 50.0}, true);
  EXPECT_EQ(p.accel_rate_hz, 500.0);
  EXPECT_EQ(p.gyro_rate_hz, 250.0);
  EXPECT_EQ(p.mag_rate_hz, 50.0);
}

TEST(SimSamples, SameSeedSameSamplesOtherSeedOtherNoise) {
  SimParams p = params_for(Scenario::kDrive, 3.0);
  p.seed = 42;
  const auto a = all_samples(p), b = all_samples(p);
  p.seed = 43;
  const auto c = all_samples(p);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_EQ(a.size(), c.size());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].stamp_ns, b[i].stamp_ns);
    ASSERT_EQ(a[i].value, b[i].value) << i;  // bit-identical
    EXPECT_EQ(a[i].ideal, c[i].ideal);
    if (a[i].value != c[i].value) ++differ;
  }
  EXPECT_EQ(differ, a.size());
}

TEST(SimSamples, ChangingOneRateLeavesOtherSensorsNoiseUnchanged) {
  SimParams p = params_for(Scenario::kStatic, 1.0);
  const auto a = all_samples(p);
  p.mag_rate_hz = 50.0;
  const auto b = all_samples(p);
  std::vector<Eigen::Vector3d> acc_a, acc_b;
  for (const auto& s : a)
    if (s.kind == SensorKind::kAccel) acc_a.push_back(s.value);
  for (const auto& s : b)
    if (s.kind == SensorKind::kAccel) acc_b.push_back(s.value);
  EXPECT_EQ(acc_a, acc_b);
}

TEST(SimSensors, NoiseLevelsAndIronMatchParameters) {
  SimParams p = params_for(Scenario::kStatic, 30.0);
  p.trajectory.initial_heading_deg = 40.0;
  // No bias drift so the statistics are those of the white noise and the turn-on bias.
  p.accel_noise.bias_instability_sigma = p.accel_noise.bias_random_walk = 0.0;
  p.gyro_noise.bias_instability_sigma = p.gyro_noise.bias_random_walk = 0.0;
  SampleGenerator gen(p);
  Eigen::Vector3d sum[3], sum2[3];
  int n[3] = {0, 0, 0};
  for (auto& v : sum) v.setZero();
  for (auto& v : sum2) v.setZero();
  Eigen::Vector3d ideal[3];
  while (auto s = gen.next_sample()) {
    const int k = static_cast<int>(s->kind);
    sum[k] += s->value;
    sum2[k] += s->value.cwiseProduct(s->value);
    ideal[k] = s->ideal;
    ++n[k];
  }
  const double rates[3] = {p.accel_rate_hz, p.gyro_rate_hz, p.mag_rate_hz};
  const double density[3] = {p.accel_noise.white_noise_density, p.gyro_noise.white_noise_density,
                             p.mag_noise.white_noise_density};
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d mean = sum[k] / n[k];
    const Eigen::Vector3d var = sum2[k] / n[k] - mean.cwiseProduct(mean);
    const double expected_sigma = density[k] * std::sqrt(rates[k]);
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(std::sqrt(var[i]), expected_sigma, 0.1 * expected_sigma) << k << "/" << i;
    }
    Eigen::Vector3d expected_mean = ideal[k] + gen.bias(static_cast<SensorKind>(k));
    if (k == 2) expected_mean = p.soft_iron * ideal[k] + p.hard_iron_ut;
    EXPECT_LT((mean - expected_mean).norm(), 5.0 * expected_sigma / std::sqrt(n[k])) << k;
  }
  // The turn-on biases are drawn (not zero) and the accelerometer's is near its sigma.
  EXPECT_GT(gen.bias(SensorKind::kGyro).norm(), 0.0);
  EXPECT_LT(gen.bias(SensorKind::kAccel).norm(), 6.0 * p.accel_noise.turn_on_bias_sigma);
}

TEST(SimSensors, ErrorsOffGivesIdealValues) {
  SimParams p = params_for(Scenario::kTurntable, 1.0);
  p.sensor_errors = false;
  for (const auto& s : all_samples(p)) ASSERT_EQ(s.value, s.ideal);
}

// Largest angle between any of `n` evenly spread directions (Fibonacci sphere) and the closest
// of the sampled directions, deg.
double worst_gap_deg(const std::vector<Eigen::Vector3d>& dirs, int n) {
  double worst = 0.0;
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double z = 1.0 - 2.0 * (i + 0.5) / n, r = std::sqrt(1.0 - z * z);
    const Eigen::Vector3d u(r * std::cos(golden * i), r * std::sin(golden * i), z);
    double best = -1.0;
    for (const auto& d : dirs) best = std::max(best, u.dot(d));
    worst = std::max(worst, std::acos(std::min(1.0, best)) / kDeg);
  }
  return worst;
}

TEST(SimTumble, CoversTheSphereForFieldAndGravity) {
  for (double duration : {35.0, 40.0, 60.0, 90.0}) {
    SimParams p = params_for(Scenario::kTumble, duration);
    const SampleGenerator gen(p);
    std::vector<Eigen::Vector3d> field, gravity;
    for (double t = 0.0; t < duration; t += 0.05) {
      const TruthSample truth = gen.truth(t);
      field.push_back(truth.field_body.normalized());
      gravity.push_back(-truth.specific_force_body.normalized());
    }
    EXPECT_LT(worst_gap_deg(field, 300), 20.0) << duration;
    EXPECT_LT(worst_gap_deg(gravity, 300), 20.0) << duration;
  }
  // A turntable at fixed tilt does not cover the sphere: the check can fail.
  SimParams p = params_for(Scenario::kTurntable, 40.0);
  const SampleGenerator gen(p);
  std::vector<Eigen::Vector3d> field;
  for (double t = 0.0; t < 40.0; t += 0.05) field.push_back(gen.truth(t).field_body.normalized());
  EXPECT_GT(worst_gap_deg(field, 300), 45.0);
}

TEST(SimDemo, TumbleEndsLevelAtInitialHeadingThenDrives) {
  SimParams p = params_for(Scenario::kDemo, 150.0);
  p.trajectory.initial_heading_deg = 75.0;
  const SampleGenerator gen(p);
  const double t_end = p.trajectory.demo_tumble_s;
  for (double t : {t_end - 1e-6, t_end, t_end + 1e-3}) {
    const TruthSample truth = gen.truth(t);
    EXPECT_NEAR(truth.heading_deg, 75.0, 1e-3) << t;
    EXPECT_NEAR(truth.pitch_deg, 0.0, 1e-3) << t;
    EXPECT_NEAR(truth.roll_deg, 0.0, 1e-3) << t;
    EXPECT_LT(truth.motion.omega_b.norm(), 1e-3) << t;
  }
  // The drive turns through every heading and accelerates, brakes and turns within car limits.
  bool sector[12] = {};
  double max_long = 0.0, min_long = 0.0, max_lat = 0.0;
  for (double t = t_end; t < 150.0; t += 0.01) {
    const TruthSample truth = gen.truth(t);
    sector[static_cast<int>(truth.heading_deg / 30.0) % 12] = true;
    const Eigen::Matrix3d r = truth.motion.q_nb.toRotationMatrix();
    const Eigen::Vector3d a_b = r.transpose() * truth.motion.accel_n;
    max_long = std::max(max_long, a_b.x());
    min_long = std::min(min_long, a_b.x());
    max_lat = std::max(max_lat, std::abs(a_b.y()));
    ASSERT_LT(std::abs(truth.pitch_deg), 10.0);
    ASSERT_LT(std::abs(truth.roll_deg), 10.0);
  }
  for (int i = 0; i < 12; ++i) EXPECT_TRUE(sector[i]) << "heading sector " << i * 30;
  EXPECT_GT(max_long, 1.0);
  EXPECT_LT(min_long, -1.0);
  EXPECT_GT(max_lat, 1.5);
  EXPECT_LT(max_lat, 8.0);
}

}  // namespace
}  // namespace ecompass::sim

namespace ecompass::sim {
namespace {

// The vehicle scenario has the manoeuvres the issue names, at their sizes: the longest stretch of
// horizontal acceleration of at least `level` m/s^2 along (longitudinal) or across (lateral) the
// vehicle's heading.
double longest_stretch_s(const Trajectory& traj, double duration, double level, bool lateral) {
  double longest = 0.0, run = 0.0;
  const double dt = 0.01;
  for (double t = 0.0; t < duration; t += dt) {
    const TrajectoryState s = traj.state(t);
    const Eigen::Vector2d along(std::cos(s.yaw), std::sin(s.yaw)),
        across(-std::sin(s.yaw), std::cos(s.yaw));
    const double a = std::abs((lateral ? across : along).dot(s.accel_n.head<2>()));
    run = a >= level ? run + dt : 0.0;
    longest = std::max(longest, run);
  }
  return longest;
}

TEST(SimVehicle, BrakesCornersAndPassesIron) {
  TrajectoryParams tp;
  tp.scenario = Scenario::kVehicle;
  tp.duration_s = 150.0;
  tp.vibration_scale = 0.0;  // the manoeuvres alone
  const auto traj = make_trajectory(tp);
  constexpr double kG = 9.80665;
  // Braking at 0.6 g for 3 s (the longest 0.59 g stretch: the braking), cornering at 0.4 g for
  // 10 s (>= 0.39 g lateral for 10 s at least).
  EXPECT_NEAR(longest_stretch_s(*traj, 150.0, 0.59 * kG, false), 3.0, 0.15);
  EXPECT_GE(longest_stretch_s(*traj, 150.0, 0.39 * kG, true), 10.0);
  // A ramp: 8 deg of pitch somewhere; and the drive ends at rest.
  double max_pitch = 0.0;
  for (double t = 0.0; t < 150.0; t += 0.05)
    max_pitch = std::max(max_pitch, std::abs(traj->state(t).pitch));
  EXPECT_NEAR(max_pitch / kDeg, 8.0, 0.5);

  // The iron is in the truth: at least three disturbances of 5-20 uT, one lasting >= 40 s.
  SimParams p = params_for(Scenario::kVehicle, 150.0);
  SampleGenerator gen(p);
  ASSERT_GE(gen.params().disturbances.size(), 3u);
  bool long_one = false;
  for (const auto& d : gen.params().disturbances) {
    EXPECT_GE(d.field_ned_ut.norm(), 5.0);
    EXPECT_LE(d.field_ned_ut.norm(), 20.0);
    long_one |= d.duration_s >= 40.0;
  }
  EXPECT_TRUE(long_one);
  const auto& first = gen.params().disturbances.front();
  const TruthSample mid = gen.truth(first.start_s + 0.5 * first.duration_s);
  EXPECT_NEAR((mid.disturbance_ned - first.field_ned_ut).norm(), 0.0, 1e-9);
}

}  // namespace
}  // namespace ecompass::sim
