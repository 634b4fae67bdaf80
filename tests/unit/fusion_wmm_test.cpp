// World Magnetic Model 2025 (deploy/wmm, GeographicLib format) against the published check
// values in /work/shared/data/wmm/README.md, and declination from position in the estimator.
#include <gtest/gtest.h>

#include "ecompass/fusion/attitude_estimator.hpp"
#include "ecompass/fusion/world_magnetic_model.hpp"

using namespace ecompass::fusion;

namespace {
WorldMagneticModel load() {
  auto m = WorldMagneticModel::load(std::string(ECOMPASS_SOURCE_DIR) + "/deploy/wmm");
  if (!m) throw std::runtime_error(m.error());
  return *m;
}
}  // namespace

TEST(FusionWmm, MatchesPublishedCheckValues) {
  const WorldMagneticModel wmm = load();
  EXPECT_NE(wmm.description().find("World Magnetic Model 2025"), std::string::npos);
  struct Check {
    double year, height_km, lat, lon, decl_deg, total_nT;
  };
  // year, height above WGS-84 (km), lat, lon -> declination (deg), F (nT)
  const Check checks[] = {{2025.0, 66, 14, 143, -0.19, 35898.7},
                          {2025.0, 18, 0, 21, 1.29, 32594.8},
                          {2025.0, 39, -59, -8, -15.75, 28589.8}};
  for (const Check& c : checks) {
    const GeomagneticField f = wmm.field(c.year, c.lat, c.lon, c.height_km * 1000.0);
    EXPECT_NEAR(f.declination_deg, c.decl_deg, 0.006) << c.lat << "," << c.lon;
    EXPECT_NEAR(f.total_nT, c.total_nT, 0.06) << c.lat << "," << c.lon;
  }
  EXPECT_TRUE(wmm.valid_for(2027.5));
  EXPECT_FALSE(wmm.valid_for(2031.0));
}

TEST(FusionWmm, MissingModelIsAClearError) {
  const auto m = WorldMagneticModel::load("/nonexistent");
  EXPECT_FALSE(m.has_value());
  EXPECT_NE(m.error().find("/nonexistent"), std::string::npos);
}

TEST(FusionWmm, DecimalYear) {
  EXPECT_NEAR(decimal_year_from_unix_ns(1735689600LL * 1000000000LL), 2025.0, 1e-9);  // 2025-01-01
  EXPECT_NEAR(decimal_year_from_unix_ns(1751328000LL * 1000000000LL), 2025.0 + 181.0 / 365.0,
              1e-9);  // 2025-07-01
}

TEST(FusionWmm, EstimatorTakesDeclinationFromPosition) {
  const WorldMagneticModel wmm = load();
  AttitudeEstimator est;
  const double decl = est.set_position(wmm, 52.5, 13.4, 50.0, 2026.9);  // Berlin (BROAD)
  EXPECT_GT(decl, 3.0);  // east declination in central Europe, ~5 deg
  EXPECT_LT(decl, 8.0);
  const std::int64_t t = 1000000000;
  est.update_gyro(t, Eigen::Vector3d::Zero());
  est.update_accel(t, Eigen::Vector3d(0, 0, -9.81));
  est.update_mag(t, Eigen::Vector3d(20, 0, 45));
  const AttitudeEstimate e = est.estimate();
  EXPECT_EQ(e.flags & kFlagTrueHeadingInvalid, 0u);
  EXPECT_NEAR(e.true_heading_deg, e.magnetic_heading_deg + decl, 1e-9);
}
