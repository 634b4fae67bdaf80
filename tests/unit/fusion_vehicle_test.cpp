// Heading accuracy on the simulator's `vehicle` scenario (transport/sim vehicle_drive.hpp):
// braking at 0.6 g for 3 s, cornering at 0.4 g for 10 s, a roundabout, ramps, engine and road
// vibration, and iron passed (a truck alongside, a bridge, a car park). The estimator gets the
// simulator's samples in time order with the magnetometer's hard and soft iron removed exactly
// (what an accepted calibration does) and the field strength and dip as reference (calibration
// and World Magnetic Model). Scored against the truth's magnetic heading at every magnetometer
// sample after the first 10 s (start-up: initial alignment and the first rest). Fixed seeds.
// Pinned: issue 11's target, met since the heading gate (magnetic_heading_gate.hpp) rejects iron
// that turns the field without changing its strength or dip: heading RMSE mean over the ten seeds
// <= 1 deg (measured 0.97), worst |error| <= 4 deg (measured 2.8); per seed RMSE 0.4-1.4 deg;
// roll/pitch RMS 1.1-1.7 deg. Before the gate: mean 2.65, worst 6.7 (iron passed the norm/dip
// test; with the iron taken out of the magnetometer the same drive gives 0.78 / 2.5 deg).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "ecompass/fusion/attitude_estimator.hpp"
#include "ecompass/fusion/heading_flags.hpp"
#include "ecompass/fusion/rotation.hpp"
#include "ecompass/sim/sample_generator.hpp"

using namespace ecompass;
using fusion::FilterKind;

namespace {

struct DriveScore {
  double heading_rmse_deg = 0.0;
  double worst_abs_deg = 0.0;
  double within_1_sigma = 0.0;  // fraction of scored samples with |error| <= heading_sigma_deg
  double accel_flagged = 0.0;   // fraction with HEADING_FLAG_ACCEL_DISTURBED
  double accel_flagged_in_brake = 0.0;      // the same during the 0.6 g braking of the first cycle
  double mag_flagged_in_disturbance = 0.0;  // MAG_DISTURBED while a disturbance is > 3 uT
  double tilt_rmse_deg = 0.0;               // of the roll and pitch errors together
  std::size_t scored = 0;
};

constexpr double kScoreFrom_s = 10.0;

DriveScore drive(FilterKind kind, std::uint64_t seed, double duration_s = 190.0) {
  sim::SimParams p;
  p.trajectory.scenario = sim::Scenario::kVehicle;
  p.trajectory.duration_s = duration_s;
  p.trajectory.initial_heading_deg = 37.0 * static_cast<double>(seed);
  p.seed = seed;
  sim::SampleGenerator gen(p);
  fusion::AttitudeEstimatorParams ep;
  ep.filter = kind;
  fusion::AttitudeEstimator est(ep);
  est.set_magnetic_reference(p.field.strength_ut, p.field.dip_deg);
  const Eigen::Matrix3d unsoft = p.soft_iron.inverse();
  DriveScore s;
  double se = 0.0, tilt_se = 0.0;
  std::size_t within = 0, accel = 0, brake = 0, brake_flagged = 0, disturbed = 0,
              disturbed_flagged = 0;
  while (auto sample = gen.next_sample()) {
    switch (sample->kind) {
      case sim::SensorKind::kGyro:
        est.update_gyro(sample->stamp_ns, sample->value);
        continue;
      case sim::SensorKind::kAccel:
        est.update_accel(sample->stamp_ns, sample->value);
        continue;
      case sim::SensorKind::kMag:
        est.update_mag(sample->stamp_ns, unsoft * (sample->value - p.hard_iron_ut));
        break;
    }
    if (sample->t_s < kScoreFrom_s) continue;
    const fusion::AttitudeEstimate e = est.estimate();
    const sim::TruthSample truth = gen.truth(sample->t_s);
    const double err = std::abs(
        fusion::wrap_pi((e.magnetic_heading_deg - truth.magnetic_heading_deg) * fusion::kDegToRad) *
        fusion::kRadToDeg);
    se += err * err;
    tilt_se +=
        std::pow(e.roll_deg - truth.roll_deg, 2) + std::pow(e.pitch_deg - truth.pitch_deg, 2);
    s.worst_abs_deg = std::max(s.worst_abs_deg, err);
    within += err <= e.heading_sigma_deg;
    accel += (e.flags & fusion::kFlagAccelDisturbed) != 0;
    // The first braking at full 0.6 g: 26.7 .. 29.7 s (vehicle_drive.cpp: 5 s stand, 9.5 s
    // accelerating, 12 s cruise, 0.2 s blend).
    if (sample->t_s > 26.8 && sample->t_s < 29.6) {
      ++brake;
      brake_flagged += (e.flags & fusion::kFlagAccelDisturbed) != 0;
    }
    if (truth.disturbance_ned.norm() > 3.0) {
      ++disturbed;
      disturbed_flagged += (e.flags & fusion::kFlagMagDisturbed) != 0;
    }
    ++s.scored;
  }
  const double n = static_cast<double>(s.scored);
  s.heading_rmse_deg = std::sqrt(se / n);
  s.tilt_rmse_deg = std::sqrt(tilt_se / n);
  s.within_1_sigma = static_cast<double>(within) / n;
  s.accel_flagged = static_cast<double>(accel) / n;
  s.accel_flagged_in_brake =
      brake > 0 ? static_cast<double>(brake_flagged) / static_cast<double>(brake) : 0.0;
  s.mag_flagged_in_disturbance =
      disturbed > 0 ? static_cast<double>(disturbed_flagged) / static_cast<double>(disturbed) : 0.0;
  return s;
}

}  // namespace

TEST(FusionVehicle, HeadingOverTenSeedsWithinPinnedFigures) {
  for (FilterKind kind : {FilterKind::kEkf, FilterKind::kUkf}) {
    double worst_rmse = 0.0, worst_abs = 0.0, mean_rmse = 0.0;
    for (std::uint64_t seed = 1; seed <= 10; ++seed) {
      const DriveScore s = drive(kind, seed);
      std::printf(
          "vehicle %s seed %2llu: heading RMSE %.2f deg, worst %.2f deg, tilt RMSE %.2f deg, "
          "within "
          "1 sigma %.0f %%, ACCEL_DISTURBED %.0f %% (braking %.0f %%), MAG_DISTURBED in "
          "disturbances %.0f %%\n",
          std::string(fusion::to_string(kind)).c_str(), static_cast<unsigned long long>(seed),
          s.heading_rmse_deg, s.worst_abs_deg, s.tilt_rmse_deg, 100 * s.within_1_sigma,
          100 * s.accel_flagged, 100 * s.accel_flagged_in_brake,
          100 * s.mag_flagged_in_disturbance);
      ASSERT_GT(s.scored, 10000u);
      EXPECT_LE(s.heading_rmse_deg, 2.0) << "seed " << seed;
      EXPECT_LE(s.worst_abs_deg, 4.0) << "seed " << seed;
      // The flag says what happened: iron passing (disturbance > 3 uT) is flagged MAG_DISTURBED
      // (measured 76-84 % of those samples; 18 % before the heading gate; the rest is the
      // onsets below the allowance).
      EXPECT_GT(s.mag_flagged_in_disturbance, 0.65) << "seed " << seed;
      // Braking spoils pitch, cornering roll: gated per axis, the other keeps being corrected
      // (one gate for both: 2.3-4 deg).
      EXPECT_LE(s.tilt_rmse_deg, 2.0) << "seed " << seed;
      // The flag says what happened: braking at 0.6 g is a sustained linear acceleration
      // (measured 91-93 % of the braking samples flagged; the rest is the gate's onset).
      EXPECT_GT(s.accel_flagged_in_brake, 0.85) << "seed " << seed;
      worst_rmse = std::max(worst_rmse, s.heading_rmse_deg);
      worst_abs = std::max(worst_abs, s.worst_abs_deg);
      mean_rmse += s.heading_rmse_deg / 10.0;
    }
    std::printf(
        "vehicle %s, 10 seeds: heading RMSE mean %.2f, worst %.2f deg; worst |error| %.2f deg\n",
        std::string(fusion::to_string(kind)).c_str(), mean_rmse, worst_rmse, worst_abs);
    EXPECT_LE(mean_rmse, 1.0) << fusion::to_string(kind);
  }
}
