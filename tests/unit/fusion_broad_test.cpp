// Regression on real data: excerpts of two BROAD trials (tests/data/broad, CC BY 4.0, see the
// README there), scored by the dataset's own protocol implemented here:
//   q_err = q_est * q_gt^-1 (both IMU frame -> ENU); heading error 2 atan(|z/w|); inclination
//   error 2 acos(sqrt(w^2 + z^2)); total 2 acos(|w|); RMSE (deg) over samples with movement = 1
//   and finite truth. Filters start from the first sample.
// Frames: BROAD's IMU frame I has z up; body FRD = R_x(180 deg) I, so y and z of every sensor
// vector are negated; q_ENU<-I = q_ENU<-NED * q_est * q_FRD<-I with q_ENU<-NED = (0, 1/sqrt2,
// 1/sqrt2, 0) and q_FRD<-I = (0, 1, 0, 0).
// The estimator is driven as `ecompass fuse` drives it: per row gyro, accelerometer, magnetometer.
// Pinned figures are the values measured on these excerpts with a margin; the full-trial figures
// are in the report (Madgwick on the full trials: 1.26 / 7.46 deg heading).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "csv_table.hpp"
#include "ecompass/fusion/attitude_estimator.hpp"
#include "ecompass/fusion/rotation.hpp"

using namespace ecompass::fusion;

namespace {

struct Rmse {
  double total = 0, heading = 0, inclination = 0;
  std::size_t scored = 0, nonfinite_scored = 0;
  double within_sigma[3] = {0, 0, 0};  // fraction of scored samples with heading error <= k sigma
};

// smooth: the KF's offline RTS smoother over the whole excerpt, as `ecompass fuse --smooth`.
// gyro_offset (rad/s, body FRD) is added to every gyro reading: a sensor with another bias.
Rmse score_trial(const std::string& file, FilterKind kind, bool smooth = false,
                 const Eigen::Vector3d& gyro_offset = Eigen::Vector3d::Zero()) {
  const auto read = ecompass::cli::read_csv(std::string(ECOMPASS_TEST_DATA) + "/broad/" + file);
  if (!read) throw std::runtime_error(read.error());
  const auto& t = *read;
  AttitudeEstimatorParams params;
  params.filter = kind;
  AttitudeEstimator est(params);
  if (smooth && !est.record_for_smoothing(true, t.rows())) throw std::runtime_error("no smoother");
  const Eigen::Quaterniond q_enu_ned(0.0, std::sqrt(0.5), std::sqrt(0.5), 0.0);
  const Eigen::Quaterniond q_frd_i(0.0, 1.0, 0.0, 0.0);
  auto frd = [&](const char* x, const char* y, const char* z, std::size_t i) {
    return Eigen::Vector3d(t.column(x)[i], -t.column(y)[i], -t.column(z)[i]);
  };
  std::vector<AttitudeEstimate> estimates;
  std::vector<std::size_t> epochs;
  for (std::size_t i = 0; i < t.rows(); ++i) {
    const std::int64_t t_ns = std::llround(t.column("t_s")[i] * 1e9);
    if (kind != FilterKind::kKf)
      est.update_gyro(t_ns, frd("gyr_x", "gyr_y", "gyr_z", i) + gyro_offset);
    est.update_accel(t_ns, frd("acc_x", "acc_y", "acc_z", i));
    est.update_mag(t_ns, frd("mag_x", "mag_y", "mag_z", i));
    estimates.push_back(est.estimate());
    epochs.push_back(est.smoothing_epoch());
  }
  if (smooth) est.smooth_estimates(estimates, epochs);
  double se_total = 0, se_heading = 0, se_incl = 0;
  Rmse r;
  for (std::size_t i = 0; i < t.rows(); ++i) {
    const Eigen::Quaterniond gt(t.column("qw")[i], t.column("qx")[i], t.column("qy")[i],
                                t.column("qz")[i]);
    if (!(t.column("movement")[i] > 0.5) || !gt.coeffs().allFinite()) continue;
    const AttitudeEstimate& e = estimates[i];
    ++r.scored;
    if (!e.orientation.coeffs().allFinite()) {
      ++r.nonfinite_scored;
      continue;
    }
    const Eigen::Quaterniond q_est = q_enu_ned * e.orientation.normalized() * q_frd_i;
    const Eigen::Quaterniond err = q_est * gt.conjugate();
    const double w = std::abs(err.w()), z = err.z();
    const double heading = 2.0 * std::atan(std::abs(z / std::max(w, 1e-12)));
    const double incl = 2.0 * std::acos(std::clamp(std::sqrt(w * w + z * z), 0.0, 1.0));
    const double total = 2.0 * std::acos(std::clamp(w, 0.0, 1.0));
    se_heading += heading * heading;
    se_incl += incl * incl;
    se_total += total * total;
    for (int k = 0; k < 3; ++k)
      r.within_sigma[k] += heading * kRadToDeg <= (k + 1) * e.heading_sigma_deg;
  }
  const double n = static_cast<double>(r.scored - r.nonfinite_scored);
  r.heading = std::sqrt(se_heading / n) * kRadToDeg;
  r.inclination = std::sqrt(se_incl / n) * kRadToDeg;
  r.total = std::sqrt(se_total / n) * kRadToDeg;
  for (double& w : r.within_sigma) w /= n;
  return r;
}

// Scores `kind` on `file`, prints the figures under `trial` and checks every scored output is
// finite.
Rmse score_and_report(const char* file, const char* trial, FilterKind kind, bool smooth = false) {
  const Rmse r = score_trial(file, kind, smooth);
  std::printf(
      "%s %s%s: total %.2f heading %.2f inclination %.2f deg (n=%zu), heading error within "
      "1/2/3 sigma %.0f/%.0f/%.0f %%\n",
      trial, std::string(to_string(kind)).c_str(), smooth ? " smoothed" : "", r.total, r.heading,
      r.inclination, r.scored, 100 * r.within_sigma[0], 100 * r.within_sigma[1],
      100 * r.within_sigma[2]);
  EXPECT_EQ(r.nonfinite_scored, 0u);
  return r;
}

}  // namespace

TEST(FusionBroad, Trial02UndisturbedWithGyro) {
  for (FilterKind kind : {FilterKind::kEkf, FilterKind::kUkf}) {
    const Rmse r = score_and_report("broad_02_excerpt.csv", "02", kind);
    ASSERT_GT(r.scored, 4000u);
    // Measured 0.60 / 0.48 deg on this excerpt (full trial: 1.21 / 0.53; Madgwick 1.26 / 0.80).
    EXPECT_LT(r.heading, 0.75);
    EXPECT_LT(r.inclination, 0.65);
  }
}

TEST(FusionBroad, Trial02WithoutGyroKf) {
  const Rmse r = score_and_report("broad_02_excerpt.csv", "02", FilterKind::kKf);
  // Measured 3.28 / 2.84 deg on this excerpt (the full trial gives 4.94 / 4.17: the 4 deg target
  // is met on this segment only, see fusion/README.md for why).
  EXPECT_LT(r.heading, 3.6);
  EXPECT_LT(r.inclination, 3.2);
}

TEST(FusionBroad, Trial02WithoutGyroKfSmoothed) {
  // `fuse --smooth`: the RTS backward pass removes the causal filter's lag (fusion/README.md).
  const Rmse forward = score_trial("broad_02_excerpt.csv", FilterKind::kKf);
  const Rmse r = score_and_report("broad_02_excerpt.csv", "02", FilterKind::kKf, true);
  ASSERT_GT(r.scored, 4000u);
  // Measured 2.29 / 1.44 deg on this excerpt (causal 3.28 / 2.84; full trial smoothed 3.17 / 2.04,
  // causal 4.94 / 4.17: the 4 deg target is met on the full trial with smoothing).
  EXPECT_LT(r.heading, 2.6);
  EXPECT_LT(r.inclination, 1.7);
  EXPECT_LT(r.heading, forward.heading);
  EXPECT_LT(r.inclination, forward.inclination);
}

TEST(FusionBroad, Trial28MagnetPassWithoutGyroKf) {
  // Without a gyroscope a disturbed field is de-weighted, not rejected (nothing else could turn
  // the heading): the heading follows the motion past the magnet instead of freezing.
  const Rmse r = score_and_report("broad_28_excerpt.csv", "28", FilterKind::kKf);
  // Measured 46.4 / 19.2 deg on this excerpt (full trial 74.15 / 40.75; rejecting as the EKF does
  // gave 96.1 heading on the full trial).
  EXPECT_LT(r.heading, 52.0);
  EXPECT_LT(r.inclination, 22.0);
  // Smoothing cannot undo a disturbed field, but must not make the pass worse.
  const Rmse smoothed = score_and_report("broad_28_excerpt.csv", "28", FilterKind::kKf, true);
  EXPECT_LT(smoothed.heading, r.heading);
  EXPECT_LT(smoothed.inclination, r.inclination);
}

TEST(FusionBroad, Trial28MagnetPassWithGyro) {
  for (FilterKind kind : {FilterKind::kEkf, FilterKind::kUkf}) {
    const Rmse r = score_and_report("broad_28_excerpt.csv", "28", kind);
    ASSERT_GT(r.scored, 2000u);
    // Measured 0.76 / 0.93 deg on this excerpt (full trial: 1.66 / 1.52; Madgwick 7.46 / 3.70).
    EXPECT_LT(r.heading, 1.1);
    EXPECT_LT(r.inclination, 1.25);
  }
}

// A gyro bias is estimated, not followed: the excerpts with 0.5 deg/s more or less bias on
// every axis (their first rest is 5.6 s and 13.5 s long) score within 0.45 deg of the recorded
// gyro's figure. Measured 06 1.74 -> 1.40 / 2.08, 28 0.83 -> 1.01 / 0.68; before the rest
// update left the attitude alone while aligning, 1.96 -> 1.27 / 2.67 and 0.88 -> 1.36 / 0.59.
// (Madgwick's filter has no bias state: on the full trial 06 its 1.77 becomes 4.02 with the
// bias removed and 9.06 with it reversed, tests/bench/broad_madgwick.py.)
TEST(FusionBroad, AGyroBiasOfEitherSignIsEstimatedNotFollowed) {
  for (const char* trial : {"06", "28"}) {
    const std::string file = std::string("broad_") + trial + "_excerpt.csv";
    const Rmse recorded = score_trial(file, FilterKind::kEkf);
    for (double sign : {1.0, -1.0}) {
      const Eigen::Vector3d offset = Eigen::Vector3d::Constant(sign * 0.5 * kDegToRad);
      const Rmse r = score_trial(file, FilterKind::kEkf, false, offset);
      std::printf(
          "%s ekf, gyro bias %+.1f deg/s per axis: heading %.2f (as recorded %.2f), "
          "inclination %.2f (%.2f) deg\n",
          trial, sign * 0.5, r.heading, recorded.heading, r.inclination, recorded.inclination);
      EXPECT_NEAR(r.heading, recorded.heading, 0.45) << trial << " " << sign;
      EXPECT_NEAR(r.inclination, recorded.inclination, 0.1) << trial << " " << sign;
    }
  }
}

// The six further recordings (issue 11): fast rotation, slow and fast translation, tapping, a
// magnet in the room, a magnet attached to the board. Pinned: heading and inclination RMSE on
// each excerpt (measured value + margin, EKF and UKF alike), and a heading sigma that is not
// overconfident (at least 90 % of the samples within 3 sigma).
struct ExcerptPin {
  const char* file;
  const char* trial;
  double max_heading, max_inclination;
};

class FusionBroadExcerpt : public ::testing::TestWithParam<ExcerptPin> {};

TEST_P(FusionBroadExcerpt, EkfAndUkfWithinPinnedRmse) {
  const ExcerptPin& pin = GetParam();
  for (FilterKind kind : {FilterKind::kEkf, FilterKind::kUkf}) {
    const Rmse r = score_and_report(pin.file, pin.trial, kind);
    ASSERT_GT(r.scored, 2000u);
    EXPECT_LT(r.heading, pin.max_heading) << to_string(kind);
    EXPECT_LT(r.inclination, pin.max_inclination) << to_string(kind);
    EXPECT_GE(r.within_sigma[2], 0.9) << to_string(kind);
  }
}

// Measured (EKF) heading / inclination on the excerpts: see the comments; full trials in
// fusion/README.md (tests/bench/broad_table.py).
INSTANTIATE_TEST_SUITE_P(
    Issue11, FusionBroadExcerpt,
    ::testing::Values(ExcerptPin{"broad_06_excerpt.csv", "06", 2.4, 0.9},    // 1.74 / 0.75
                      ExcerptPin{"broad_10_excerpt.csv", "10", 1.45, 0.35},  // 1.25 / 0.29
                      ExcerptPin{"broad_15_excerpt.csv", "15", 1.55, 0.45},  // 1.35 / 0.34
                      ExcerptPin{"broad_25_excerpt.csv", "25", 0.5, 0.3},    // 0.32 / 0.24
                      ExcerptPin{"broad_30_excerpt.csv", "30", 1.75, 1.85},  // 1.43 / 1.57
                      ExcerptPin{"broad_34_excerpt.csv", "34", 1.15, 0.9}),  // 0.87 / 0.76
    [](const auto& param_info) { return std::string("trial") + param_info.param.trial; });
