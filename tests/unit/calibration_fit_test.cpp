// EllipsoidFit on generated data: the issue's figures, rejections and model choice.
#include <gtest/gtest.h>

#include "calibration_sim.hpp"
#include "ecompass/calibration/algebraic_fit.hpp"
#include "ecompass/calibration/coverage.hpp"
#include "ecompass/calibration/ellipsoid_fit.hpp"

using namespace ecompass::calibration;
using namespace ecompass::calibration::testing;

namespace {

struct Outcome {
  FitResult fit;
  double heading_err = 0, hard_iron_err = 0;
};

Outcome run(const SimCase& c, const EllipsoidFit::Params& params = {}) {
  const SimData d = simulate(c);
  Outcome o;
  o.fit = EllipsoidFit(params).fit(d.mag, d.accel);
  if (o.fit.accepted()) {
    o.heading_err = heading_rms_error_deg(o.fit.calibration, c);
    o.hard_iron_err = hard_iron_error_pct(o.fit.calibration, c);
  }
  return o;
}

std::string describe(const SimCase& c) {
  return "seed " + std::to_string(c.seed) + " field " + std::to_string(c.field_uT) + " dip " +
         std::to_string(c.dip_deg) + " noise " + std::to_string(c.mag_noise_uT) + " n " +
         std::to_string(c.samples);
}

// The issue's matrix: random cases plus the corners (weak field + strongest noise, steepest
// dips, largest hard iron, fewest samples).
std::vector<SimCase> matrix(Coverage cov) {
  std::vector<SimCase> cases;
  for (unsigned s = 1; s <= 5; ++s) cases.push_back(random_case(s, cov));
  std::mt19937 rng(42);
  for (double dip : {-75.0, 75.0}) {
    SimCase c;
    c.coverage = cov;
    c.field_uT = 25.0;
    c.dip_deg = dip;
    c.mag_noise_uT = 0.5;                                 // 2 % of the field
    c.hard_iron_uT = Eigen::Vector3d(75.0, -75.0, 60.0);  // 3x the field
    c.distortion = random_soft_iron(rng);
    // With 2 % noise at dip 75 deg, the information in fewer samples does not support 0.3 deg
    // (the predicted uncertainty says so); 3000 is the top of the issue's range.
    c.samples = 3000;
    c.seed = dip > 0 ? 101 : 102;
    cases.push_back(c);
  }
  SimCase few = random_case(7, cov);
  few.samples = 300;
  few.mag_noise_uT = 0.6;
  cases.push_back(few);
  return cases;
}

}  // namespace

TEST(CalibrationFit, WholeSphereMeetsIssueFigures) {
  for (const auto& c : matrix(Coverage::kSphere)) {
    const Outcome o = run(c);
    ASSERT_TRUE(o.fit.accepted()) << describe(c) << ": " << o.fit.reason;
    EXPECT_LE(o.heading_err, 0.3) << describe(c) << " predicted "
                                  << o.fit.metrics.heading_uncertainty_deg;
    EXPECT_LE(o.hard_iron_err, 1.5) << describe(c);
    EXPECT_LE(o.heading_err, 3.0 * o.fit.metrics.heading_uncertainty_deg) << describe(c);
    EXPECT_EQ(o.fit.model, Model::kFull) << describe(c);
    EXPECT_NEAR(o.fit.metrics.dip_deg, c.dip_deg, 1.0) << describe(c);
    EXPECT_GT(o.fit.metrics.coverage_pct, 80.0) << describe(c);
  }
}

TEST(CalibrationFit, Tilt60MeetsIssueFigures) {
  for (const auto& c : matrix(Coverage::kTilt60)) {
    const Outcome o = run(c);
    ASSERT_TRUE(o.fit.accepted()) << describe(c) << ": " << o.fit.reason;
    EXPECT_LE(o.heading_err, 0.3) << describe(c) << " predicted "
                                  << o.fit.metrics.heading_uncertainty_deg;
    EXPECT_LE(o.hard_iron_err, 1.5) << describe(c);
    EXPECT_LE(o.heading_err, 3.0 * o.fit.metrics.heading_uncertainty_deg) << describe(c);
  }
}

TEST(CalibrationFit, Tilt30WithAccelerometerBeatsIssueFigures) {
  // Issue: ML + dip reaches 0.02-0.15 deg on most cases and 1-11 deg on the worst.
  int within_015 = 0, n = 0;
  for (const auto& c : matrix(Coverage::kTilt30)) {
    const Outcome o = run(c);
    ASSERT_TRUE(o.fit.accepted()) << describe(c) << ": " << o.fit.reason;
    const bool worst = c.mag_noise_uT / c.field_uT >= 0.015 && std::abs(c.dip_deg) > 60.0;
    EXPECT_LE(o.heading_err, worst ? 3.0 : 0.5)
        << describe(c) << " predicted " << o.fit.metrics.heading_uncertainty_deg;
    EXPECT_LE(o.heading_err, 3.0 * o.fit.metrics.heading_uncertainty_deg) << describe(c);
    within_015 += o.heading_err <= 0.15;
    ++n;
  }
  EXPECT_GE(within_015, n / 2);
}

TEST(CalibrationFit, Tilt30WithoutAccelerometerIsFlaggedNotTrusted) {
  SimCase c = random_case(3, Coverage::kTilt30);  // dip -75: a cap of directions
  c.with_accel = false;
  const Outcome o = run(c);
  if (o.fit.accepted()) {
    // Either poorly determined (and says so) or honest about its error.
    EXPECT_TRUE(o.fit.quality == Quality::kPoor ||
                o.heading_err <= 3.0 * o.fit.metrics.heading_uncertainty_deg)
        << o.heading_err << " vs " << o.fit.metrics.heading_uncertainty_deg;
  }
}

TEST(CalibrationFit, RejectsTooFewSamples) {
  SimCase c;
  c.samples = 12;
  const Outcome o = run(c);
  EXPECT_EQ(o.fit.rejection, Rejection::kTooFewSamples);
  EXPECT_NE(o.fit.reason.find("too few samples"), std::string::npos);
}

TEST(CalibrationFit, RejectsConstantAndCoplanarReadings) {
  std::vector<Eigen::Vector3d> constant(200, Eigen::Vector3d(10, 20, 30));
  EXPECT_EQ(EllipsoidFit().fit(constant).rejection, Rejection::kDegenerate);
  std::vector<Eigen::Vector3d> circle;
  for (int i = 0; i < 200; ++i) {
    const double a = 2 * M_PI * i / 200.0;
    circle.emplace_back(30 * std::cos(a) + 5, 30 * std::sin(a) - 3, 40.0);
  }
  const FitResult r = EllipsoidFit().fit(circle);
  EXPECT_EQ(r.rejection, Rejection::kDegenerate);
  EXPECT_NE(r.reason.find("coplanar"), std::string::npos);
}

TEST(CalibrationFit, TheFittedDipIsAlwaysWithinNinetyDegrees) {
  // The accelerometer says the sensor never tilted while the field turned all around (its
  // readings replaced by a constant, as a hostile user did to a recording): inconsistent.
  // Whatever the fit makes of it, the dip it reports is a dip (the solver, which constrains it
  // through sin(dip) only, had left one such case at 113 deg, which every loader refuses).
  int finite = 0;
  for (unsigned seed = 1; seed <= 12; ++seed) {
    SimCase c;
    c.seed = seed;
    c.hard_iron_uT = Eigen::Vector3d(5.0 * seed, -3.0, 2.0);
    SimData d = simulate(c);
    for (auto& a : d.accel) a = Eigen::Vector3d(0.3, -0.2, -9.8);
    const FitResult f = EllipsoidFit().fit(d.mag, d.accel);
    if (!std::isfinite(f.metrics.dip_deg)) continue;
    ++finite;
    EXPECT_LE(std::abs(f.metrics.dip_deg), 90.0) << "seed " << seed << ": " << f.reason;
  }
  EXPECT_GT(finite, 0);
}

TEST(CalibrationFit, RejectsFieldOutOfRange) {
  SimCase c;
  c.field_uT = 150.0;
  c.mag_noise_uT = 0.5;
  const Outcome o = run(c);
  EXPECT_EQ(o.fit.rejection, Rejection::kFieldOutOfRange);
  EllipsoidFit::Params p;
  p.max_field_uT = 200.0;
  EXPECT_TRUE(run(c, p).fit.accepted());
}

TEST(CalibrationFit, RejectsPoorCoverage) {
  // All readings within a few degrees of one direction (sensor barely moved).
  SimCase c;
  c.coverage = Coverage::kTilt30;
  c.with_accel = false;
  const SimData d = simulate(c);
  std::vector<Eigen::Vector3d> narrow;
  std::mt19937 rng(5);
  std::normal_distribution<double> nd;
  for (int i = 0; i < 300; ++i) {
    const Eigen::Vector3d dir = (Eigen::Vector3d(1, 0, 0) + 0.12 * draw3(rng, nd)).normalized();
    narrow.push_back(45.0 * dir + 0.2 * draw3(rng, nd));
  }
  const FitResult r = EllipsoidFit().fit(narrow);
  EXPECT_FALSE(r.accepted() && r.quality == Quality::kGood) << r.reason;
  (void)d;
}

TEST(CalibrationFit, AutoModelChoosesSphereForUndistortedData) {
  SimCase c;
  c.hard_iron_uT = Eigen::Vector3d(12, -7, 30);
  c.distortion = Eigen::Matrix3d::Identity();
  const Outcome o = run(c);
  ASSERT_TRUE(o.fit.accepted());
  EXPECT_EQ(o.fit.model, Model::kSphere) << o.fit.reason;
  EXPECT_NE(o.fit.reason.find("BIC"), std::string::npos);
}

TEST(CalibrationFit, AutoModelChoosesDiagForAxisScales) {
  SimCase c;
  c.hard_iron_uT = Eigen::Vector3d(12, -7, 30);
  c.distortion = Eigen::Vector3d(0.8, 1.1, 1.25).asDiagonal();
  c.mag_noise_uT = 0.1;
  const Outcome o = run(c);
  ASSERT_TRUE(o.fit.accepted());
  EXPECT_EQ(o.fit.model, Model::kDiag) << o.fit.reason;
}

TEST(CalibrationFit, ForcedModelIsUsedAndSaysSo) {
  SimCase c;
  c.distortion = random_soft_iron(*std::make_unique<std::mt19937>(3));
  EllipsoidFit::Params p;
  p.model = Model::kSphere;
  const Outcome o = run(c, p);
  ASSERT_TRUE(o.fit.accepted());
  EXPECT_EQ(o.fit.model, Model::kSphere);
  EXPECT_NE(o.fit.reason.find("requested"), std::string::npos);
  // A sphere cannot absorb soft iron: the residual shows it.
  EXPECT_GT(o.fit.metrics.fit_error_pct, 2.0);
  // ...and the result is not passed off as good: the model is wrong.
  EXPECT_EQ(o.fit.quality, Quality::kPoor);
  EXPECT_NE(o.fit.hint.find("full model"), std::string::npos) << o.fit.hint;
}

TEST(CalibrationFit, PoorFitGivesMotionHint) {
  // Few, noisy samples of a band at a steep dip: poorly determined against a strict limit.
  SimCase c = random_case(3, Coverage::kTilt30);
  c.samples = 150;
  c.mag_noise_uT = 0.6;
  EllipsoidFit::Params p;
  p.heading_uncertainty_limit_deg = 0.05;  // strict limit: forces "poor"
  const Outcome o = run(c, p);
  ASSERT_TRUE(o.fit.accepted()) << o.fit.reason;
  EXPECT_EQ(o.fit.quality, Quality::kPoor)
      << o.fit.reason << " sigma " << o.fit.metrics.heading_uncertainty_deg;
  EXPECT_FALSE(o.fit.hint.empty());
}

TEST(CalibrationFit, LiGriffithsRecoversExactEllipsoid) {
  SimCase c;
  c.mag_noise_uT = 0.0;
  c.with_accel = false;
  c.hard_iron_uT = Eigen::Vector3d(100, -40, 20);
  c.distortion = random_soft_iron(*std::make_unique<std::mt19937>(9));
  const SimData d = simulate(c);
  const auto e = fit_ellipsoid_li_griffiths(d.mag);
  ASSERT_TRUE(e.has_value());
  EXPECT_LT((e->center - c.hard_iron_uT).norm(), 1e-6);
}

TEST(CalibrationFit, CoverageBinsAreEqualAreaAndCountHits) {
  std::vector<Eigen::Vector3d> one = {Eigen::Vector3d(0, 0, 1)};
  EXPECT_NEAR(coverage_percent(one), 100.0 / (kCoverageBands * kCoverageSectors), 1e-9);
  SimCase c;
  c.samples = 5000;
  const SimData d = simulate(c);
  std::vector<Eigen::Vector3d> dirs;
  for (const auto& m : d.mag) dirs.push_back(m);
  EXPECT_GT(coverage_percent(dirs), 99.0);
}

#include "ecompass/calibration/accel_calibration.hpp"

TEST(AccelCalibration, RecoversOffsetScaleAndCrossAxis) {
  std::mt19937 rng(21);
  std::normal_distribution<double> nd;
  Eigen::Matrix3d m;  // raw = M g_body + offset
  m << 1.02, 0.01, -0.015, 0.01, 0.97, 0.02, -0.015, 0.02, 1.04;
  const Eigen::Vector3d offset(0.25, -0.4, 0.15);
  std::vector<Eigen::Vector3d> samples;
  for (int i = 0; i < 24; ++i) {
    const Eigen::Vector3d dir = draw3(rng, nd).normalized();
    samples.push_back(m * (kG * dir) + offset + 0.005 * draw3(rng, nd));
  }
  const AccelCalibrationResult r = AccelCalibration().fit(samples);
  ASSERT_TRUE(r.accepted()) << r.reason;
  EXPECT_LT((r.offset_mps2 - offset).norm(), 0.02);
  EXPECT_LT((r.scale * m - Eigen::Matrix3d::Identity()).norm(), 0.005);
  for (const auto& s : samples) EXPECT_NEAR(r.apply(s).norm(), kG, 0.03);
}

TEST(AccelCalibration, RejectsTooFewAndCoplanar) {
  std::vector<Eigen::Vector3d> few(5, Eigen::Vector3d(0, 0, -kG));
  EXPECT_EQ(AccelCalibration().fit(few).rejection, Rejection::kTooFewSamples);
  std::vector<Eigen::Vector3d> flat;
  for (int i = 0; i < 20; ++i)
    flat.emplace_back(kG * std::cos(i * 0.3), kG * std::sin(i * 0.3), 0.0);
  EXPECT_EQ(AccelCalibration().fit(flat).rejection, Rejection::kDegenerate);
}

TEST(CalibrationFit, ForcedSimplerModelIsPoorAndItsUncertaintyCoversItsError) {
  std::mt19937 rng(21);
  SimCase c;
  c.distortion = random_soft_iron(rng, 0.9, 1.12);
  c.hard_iron_uT = Eigen::Vector3d(20, -35, 12);
  c.mag_noise_uT = 0.3;
  c.samples = 1000;
  for (Model forced : {Model::kSphere, Model::kDiag}) {
    EllipsoidFit::Params p;
    p.model = forced;
    const Outcome o = run(c, p);
    ASSERT_TRUE(o.fit.accepted()) << o.fit.reason;
    EXPECT_EQ(o.fit.model, forced);
    EXPECT_EQ(o.fit.quality, Quality::kPoor) << to_string(forced) << ": " << o.fit.reason;
    EXPECT_NE(o.fit.hint.find("use the full model"), std::string::npos) << o.fit.hint;
    EXPECT_GE(o.fit.metrics.heading_uncertainty_deg, o.heading_err)
        << to_string(forced) << ": predicted " << o.fit.metrics.heading_uncertainty_deg
        << " deg, actual " << o.heading_err << " deg";
  }
  // The data's own choice is not affected.
  EllipsoidFit::Params full;
  full.model = Model::kFull;
  const Outcome o = run(c, full);
  EXPECT_EQ(o.fit.quality, Quality::kGood) << o.fit.reason << " " << o.fit.hint;
}

TEST(CalibrationFit, FiguresDescribeTheCalibrationWritten) {
  // Few noisy readings of a band: a large bias correction, so the refined fit and the
  // calibration written differ most.
  for (unsigned seed : {3u, 5u}) {
    SimCase c = random_case(seed, Coverage::kTilt30);
    c.samples = 200;
    c.mag_noise_uT = 0.6;
    const SimData d = simulate(c);
    const FitResult f = EllipsoidFit().fit(d.mag, d.accel);
    ASSERT_TRUE(f.accepted()) << f.reason;
    double ss = 0.0;
    for (const auto& m : d.mag)
      ss += std::pow(f.calibration.apply(m).norm() - f.calibration.field_uT, 2);
    const double measured_pct =
        100.0 * std::sqrt(ss / static_cast<double>(d.mag.size())) / f.calibration.field_uT;
    EXPECT_NEAR(f.metrics.fit_error_pct, measured_pct, 1e-9 * measured_pct + 1e-12)
        << "seed " << seed;
    EXPECT_EQ(f.metrics.field_uT, f.calibration.field_uT);
  }
}

TEST(CalibrationFit, FlatRecordingIsRejectedForCoverageFirst) {
  // Yaw only (a vehicle on level ground): roll and pitch wobble by 2.5 deg, enough not to be
  // coplanar, far too little to see the ellipsoid.
  std::mt19937 rng(8);
  std::normal_distribution<double> nd;
  std::uniform_real_distribution<double> uni(0.0, 2 * M_PI);
  const Eigen::Matrix3d a = random_soft_iron(rng);
  const Eigen::Vector3d b(30, -20, 45);
  const Eigen::Vector3d h = field_ned(48.0, 64.0);
  std::vector<Eigen::Vector3d> mag, acc;
  for (int i = 0; i < 800; ++i) {
    const double yaw = uni(rng);  // drawn last to first, as gcc evaluated these arguments
    const double pitch = 2.5 * nd(rng) * kDegRad;
    const double roll = 2.5 * nd(rng) * kDegRad;
    const Eigen::Matrix3d r = body_to_ned(roll, pitch, yaw);
    mag.push_back(a * (r.transpose() * h) + b + 0.3 * draw3(rng, nd));
    acc.push_back(r.transpose() * Eigen::Vector3d(0, 0, -kG) + 0.02 * draw3(rng, nd));
  }
  // Without gravity the ellipsoid is unobservable: the fit wanders off (a field of hundreds of
  // uT) and the reason must be the motion, not the field.
  const FitResult f = EllipsoidFit().fit(mag);
  EXPECT_EQ(f.rejection, Rejection::kPoorCoverage) << f.reason;
  EXPECT_EQ(f.reason.rfind("poor coverage", 0), 0u) << f.reason;
  // With gravity the dip constraint pins the vertical; tilted headings stay unknown: not good.
  const FitResult g = EllipsoidFit().fit(mag, acc);
  EXPECT_NE(g.quality, Quality::kGood)
      << g.reason << " sigma " << g.metrics.heading_uncertainty_deg;

  // A vehicle brakes and corners: 0.25 g across the body in any direction tilts the specific
  // force by 14 deg while |f| stays within the static tolerance, so the accelerometer alone
  // says "tilted widely". The readings' own shape (close to one plane) says the motion was
  // flat: rejected for coverage, not for a field of hundreds of uT blamed on disturbances.
  std::vector<Eigen::Vector3d> driving;
  for (std::size_t i = 0; i < mag.size(); ++i) {
    const double dir = uni(rng);
    driving.push_back(acc[i] + 0.25 * kG * Eigen::Vector3d(std::cos(dir), std::sin(dir), 0.0));
  }
  const FitResult v = EllipsoidFit().fit(mag, driving);
  EXPECT_EQ(v.rejection, Rejection::kPoorCoverage) << v.reason;
  EXPECT_NE(v.reason.find("close to one plane"), std::string::npos) << v.reason;
  EXPECT_EQ(v.reason.find("tilted widely"), std::string::npos) << v.reason;
}
