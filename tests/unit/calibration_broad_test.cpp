// Calibration on real sensor noise: BROAD trial 02 (already calibrated, |B| about 44 uT; excerpt
// and CC BY 4.0 attribution in tests/data/calibration/), distorted with a known hard and soft iron.
#include "calibration_broad.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

#include "ecompass/calibration/ellipsoid_fit.hpp"

using namespace ecompass::calibration;

using ecompass::calibration::testing::Recording;

namespace {

Recording load() {
  return ecompass::calibration::testing::load_broad("02");
}

}  // namespace

TEST(CalibrationBroad, UndistortedRecordingIsNearlyCalibrated) {
  const Recording r = load();
  ASSERT_GT(r.mag.size(), 2000u);
  const FitResult f = EllipsoidFit().fit(r.mag, r.acc);
  ASSERT_TRUE(f.accepted()) << f.reason;
  EXPECT_NEAR(f.calibration.field_uT, 44.0, 2.0);
  EXPECT_LT(f.calibration.hard_iron_uT.norm(), 0.05 * 44.0);
  EXPECT_NEAR(std::abs(f.metrics.dip_deg), 69.0, 3.0);
}

TEST(CalibrationBroad, RecoversKnownDistortion) {
  const Recording r = load();
  ASSERT_GT(r.mag.size(), 2000u);
  const FitResult f0 = EllipsoidFit().fit(r.mag, r.acc);
  ASSERT_TRUE(f0.accepted()) << f0.reason;

  std::mt19937 rng(11);
  const Eigen::Matrix3d a = ecompass::calibration::testing::random_soft_iron(rng);
  const Eigen::Vector3d b(95.0, -120.0, 60.0);  // up to ~3x the field
  std::vector<Eigen::Vector3d> distorted;
  for (const auto& m : r.mag) distorted.push_back(a * m + b);
  const FitResult f = EllipsoidFit().fit(distorted, r.acc);
  ASSERT_TRUE(f.accepted()) << f.reason;
  EXPECT_EQ(f.model, Model::kFull) << f.reason;

  // Equivariance: the distorted data's calibration is the original's composed with the known
  // distortion: hard iron b + A b0, soft iron proportional to W0 A^-1.
  const Eigen::Vector3d b_expected = b + a * f0.calibration.hard_iron_uT;
  EXPECT_LT((f.calibration.hard_iron_uT - b_expected).norm() / 44.0, 0.015)
      << f.calibration.hard_iron_uT.transpose() << " vs " << b_expected.transpose();
  const Eigen::Matrix3d w_expected = f0.calibration.soft_iron * a.inverse();
  const Eigen::Matrix3d ratio = f.calibration.soft_iron * w_expected.inverse();
  const double scale = std::cbrt(ratio.determinant());
  EXPECT_LT((ratio / scale - Eigen::Matrix3d::Identity()).norm(), 0.02) << ratio;
  // And against the truth of the distortion itself (the maker's calibration is good to ~2 %).
  EXPECT_LT((f.calibration.hard_iron_uT - b).norm() / 44.0, 0.05);
}

TEST(CalibrationBroad, ForcedSimplerModelsAreNotGradedGoodOnRealNoise) {
  const Recording r = load();
  ASSERT_GT(r.mag.size(), 2000u);
  std::mt19937 rng(5);
  const Eigen::Matrix3d a = ecompass::calibration::testing::random_soft_iron(rng, 0.85, 1.15);
  std::vector<Eigen::Vector3d> distorted;
  for (const auto& m : r.mag) distorted.push_back(a * m + Eigen::Vector3d(40.0, -25.0, 70.0));
  const FitResult full = EllipsoidFit().fit(distorted, r.acc);
  ASSERT_TRUE(full.accepted()) << full.reason;
  ASSERT_EQ(full.model, Model::kFull) << full.reason;
  for (Model forced : {Model::kSphere, Model::kDiag}) {
    EllipsoidFit::Params p;
    p.model = forced;
    const FitResult f = EllipsoidFit(p).fit(distorted, r.acc);
    ASSERT_TRUE(f.accepted()) << f.reason;
    EXPECT_EQ(f.quality, Quality::kPoor) << to_string(forced) << ": " << f.reason;
    // Its error against the full fit (the measure) is within what it claims.
    const double off = ecompass::calibration::testing::heading_rms_difference_deg(
        full.calibration, f.calibration, full.metrics.dip_deg);
    EXPECT_GE(f.metrics.heading_uncertainty_deg, off) << to_string(forced);
  }
}
