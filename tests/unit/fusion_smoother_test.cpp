// Offline RTS smoother of the linear KF (rts_smoother.hpp) through AttitudeEstimator, as
// `ecompass fuse --smooth` drives it: on a generated noisy turn the smoothed estimate is closer to
// the truth than the causal filter's, a turn through 0/360 has no jump, the smoothed covariance
// is no larger than the filtered one, and the recording is exact bookkeeping (one epoch per
// prediction, the last epoch equal to the filter's final state).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "ecompass/fusion/attitude_estimator.hpp"
#include "ecompass/fusion/rotation.hpp"
#include "ecompass/fusion/rts_smoother.hpp"
#include "fusion_synthetic.hpp"

using namespace ecompass::fusion;
using namespace ecompass::fusion::test;

namespace {

struct TurnRun {
  std::vector<double> truth_heading_deg;
  std::vector<AttitudeEstimate> forward, smoothed;
  std::vector<std::size_t> epochs;
  std::size_t smoothed_states = 0, predictions = 0;
};

// A hand-held-like turn without gyroscope at 200 Hz: heading from `start_deg` at a rate that
// swings sinusoidally around `mean_rate_dps`, with a pitch/roll wobble, and accelerometer noise
// (linear acceleration, 0.4 m/s^2 per axis) and magnetometer noise (0.6 uT per axis).
TurnRun run_turn(double start_deg, double mean_rate_dps, double seconds, unsigned seed) {
  AttitudeEstimatorParams p;
  p.filter = FilterKind::kKf;
  AttitudeEstimator est(p);
  const int n = static_cast<int>(seconds * 200.0);
  EXPECT_TRUE(est.record_for_smoothing(true, static_cast<std::size_t>(n)));
  Noise noise(seed);
  TurnRun r;
  for (int i = 0; i < n; ++i) {
    const double t = i / 200.0;
    const double heading_deg = start_deg + mean_rate_dps * t + 40.0 * std::sin(1.3 * t);
    const double pitch_deg = 15.0 * std::sin(0.7 * t), roll_deg = 20.0 * std::sin(0.9 * t + 0.5);
    const Eigen::Quaterniond q =
        quaternion_from_euler(roll_deg * kDegToRad, pitch_deg * kDegToRad, heading_deg * kDegToRad);
    const std::int64_t t_ns = std::llround(t * 1e9);
    est.update_accel(t_ns, accel_at(q) + noise.vec(0.4));
    est.update_mag(t_ns, mag_at(q) + noise.vec(0.6));
    r.truth_heading_deg.push_back(wrap_two_pi(heading_deg * kDegToRad) * kRadToDeg);
    r.forward.push_back(est.estimate());
    r.epochs.push_back(est.smoothing_epoch());
  }
  r.predictions = est.smoothing_epoch();
  const std::vector<HeadingKalmanFilter::State> states = est.take_smoothed_kf_states();
  r.smoothed_states = states.size();
  for (std::size_t i = 0; i < r.forward.size(); ++i)
    r.smoothed.push_back(est.smoothed_estimate(r.forward[i], states.at(r.epochs[i])));
  return r;
}

// Heading RMSE (deg) after the first second.
double heading_rmse(const TurnRun& r, const std::vector<AttitudeEstimate>& est) {
  double se = 0.0;
  std::size_t n = 0;
  for (std::size_t i = 200; i < est.size(); ++i) {
    const double d = heading_diff_deg(est[i].magnetic_heading_deg, r.truth_heading_deg[i]);
    se += d * d;
    ++n;
  }
  return std::sqrt(se / static_cast<double>(n));
}

}  // namespace

TEST(FusionSmoother, ReducesHeadingErrorOfANoisyTurn) {
  const TurnRun r = run_turn(30.0, 60.0, 10.0, 7);
  ASSERT_EQ(r.smoothed_states, r.predictions + 1);
  const double forward = heading_rmse(r, r.forward), smoothed = heading_rmse(r, r.smoothed);
  std::printf("noisy turn: heading RMSE forward %.2f deg, smoothed %.2f deg\n", forward, smoothed);
  EXPECT_GT(forward, 0.5);  // the case is not trivial: the causal filter lags and is noisy
  EXPECT_LT(smoothed, 0.7 * forward);
  // The smoothed sigma uses the samples on both sides: never above the filtered one.
  for (std::size_t i = 0; i < r.forward.size(); ++i)
    EXPECT_LE(r.smoothed[i].heading_sigma_deg, r.forward[i].heading_sigma_deg + 1e-9) << i;
}

TEST(FusionSmoother, TurnThroughNorthHasNoJump) {
  // 5 + 40 sin(1.3 t) deg: swings through north both ways, at up to 52 deg/s.
  const TurnRun r = run_turn(5.0, 0.0, 8.0, 3);
  std::size_t crossings = 0;
  for (std::size_t i = 1; i < r.smoothed.size(); ++i) {
    const double a = r.smoothed[i - 1].magnetic_heading_deg, b = r.smoothed[i].magnetic_heading_deg;
    ASSERT_GE(b, 0.0);
    ASSERT_LT(b, 360.0);
    if (std::abs(b - a) > 180.0) ++crossings;  // the value wrapped between 0 and 360
    // 5 ms apart at < 60 deg/s: any step above a few degrees would be a jump.
    EXPECT_LT(std::abs(heading_diff_deg(b, a)), 3.0) << "row " << i << ": " << a << " -> " << b;
  }
  EXPECT_GE(crossings, 2u);
  EXPECT_LT(heading_rmse(r, r.smoothed), heading_rmse(r, r.forward));
}

TEST(FusionSmoother, LastEpochIsTheFilterStateAndFlagsFollowTheSmoothedSigma) {
  const TurnRun r = run_turn(100.0, 20.0, 3.0, 11);
  // Smoothing changes nothing at the end of the recording (no later samples).
  const AttitudeEstimate& f = r.forward.back();
  const AttitudeEstimate& s = r.smoothed.back();
  EXPECT_DOUBLE_EQ(s.magnetic_heading_deg, f.magnetic_heading_deg);
  EXPECT_DOUBLE_EQ(s.heading_sigma_deg, f.heading_sigma_deg);
  EXPECT_EQ(s.flags, f.flags);
  // At the start the forward pass is still settling (INITIALIZING); the smoothed estimate there
  // uses the later samples: its flag follows its own sigma.
  EXPECT_NE(r.forward.front().flags & kFlagInitializing, 0u);
  EXPECT_LT(r.smoothed.front().heading_sigma_deg, r.forward.front().heading_sigma_deg);
  for (const AttitudeEstimate& e : r.smoothed)
    EXPECT_EQ((e.flags & kFlagInitializing) != 0,
              e.heading_sigma_deg > AttitudeEstimatorParams{}.converged_heading_sigma_deg);
}

TEST(FusionSmoother, QuaternionFiltersHaveNoSmoother) {
  for (FilterKind kind : {FilterKind::kEkf, FilterKind::kUkf}) {
    AttitudeEstimatorParams p;
    p.filter = kind;
    AttitudeEstimator est(p);
    EXPECT_FALSE(est.record_for_smoothing(true));
    est.update_accel(0, Eigen::Vector3d(0, 0, -kG));
    est.update_mag(0, mag_at(Eigen::Quaterniond::Identity()));
    est.update_accel(10'000'000, Eigen::Vector3d(0, 0, -kG));
    EXPECT_EQ(est.smoothing_epoch(), 0u);
  }
}
