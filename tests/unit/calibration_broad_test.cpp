// Calibration on real sensor noise: BROAD trial 02 (already calibrated, |B| about 44 uT; excerpt
// and CC BY 4.0 attribution in tests/data/calibration/), distorted with a known hard and soft iron.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

#include "calibration_sim.hpp"
#include "csv_table.hpp"
#include "ecompass/calibration/ellipsoid_fit.hpp"

using namespace ecompass::calibration;

namespace {

struct Recording {
  std::vector<Eigen::Vector3d> mag, acc;
};

Recording load() {
  Recording r;
  const auto csv = ecompass::cli::read_csv(std::string(ECOMPASS_TEST_DATA) + "/calibration/broad_02_frd_every20.csv");
  if (!csv.table) return r;
  const auto& t = *csv.table;
  for (std::size_t i = 0; i < t.rows(); ++i) {
    r.mag.emplace_back(t.column("mag_x")[i], t.column("mag_y")[i], t.column("mag_z")[i]);
    r.acc.emplace_back(t.column("acc_x")[i], t.column("acc_y")[i], t.column("acc_z")[i]);
  }
  return r;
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
