// MagneticHeadingGate alone: the allowance and its three terms, the bounded rejection, and the
// hold while another test rejects the field. Angles in rad unless named _deg.
#include <gtest/gtest.h>

#include <cmath>

#include "ecompass/fusion/magnetic_heading_gate.hpp"
#include "ecompass/fusion/rotation.hpp"

using ecompass::fusion::kDegToRad;
using ecompass::fusion::MagneticHeadingGate;
using ecompass::fusion::MagneticHeadingGateResult;

namespace {

constexpr double kDt = 0.01;  // 100 Hz magnetometer
const Eigen::Vector3d kStill = Eigen::Vector3d::Zero();

// Feeds a constant innovation (and the filter's heading variance, rad^2) for `seconds`; returns
// the last result and counts rejections.
MagneticHeadingGateResult feed(MagneticHeadingGate& g, double innovation, double seconds,
                               int* rejected = nullptr, double variance = 0.0,
                               const Eigen::Vector3d& rate = kStill) {
  MagneticHeadingGateResult r;
  const int n = static_cast<int>(std::lround(seconds / kDt));
  for (int i = 0; i < n; ++i) {
    r = g.update(innovation, variance, rate, kDt);
    if (rejected && r.reject) ++*rejected;
  }
  return r;
}

}  // namespace

TEST(MagneticHeadingGate, PassesAFieldWithinTheBaseAllowanceAndRejectsOneBeyondIt) {
  MagneticHeadingGate g;
  int rejected = 0;
  feed(g, 2.0 * kDegToRad, 20.0, &rejected);  // below 2.5 deg
  EXPECT_EQ(rejected, 0);
  const MagneticHeadingGateResult r = feed(g, 6.0 * kDegToRad, 5.0, &rejected);
  EXPECT_TRUE(r.reject);
  EXPECT_NEAR(r.allowance_rad, 2.5 * kDegToRad, 1e-12);  // still: no drift allowance
  EXPECT_NEAR(r.innovation_rad, (6.0 - 4.0 * std::exp(-5.0 / 2.0)) * kDegToRad, 0.01 * kDegToRad);
  // The low-pass (2 s) delays the onset: from 2 deg toward 6 the average passes 2.5 deg after
  // ~0.27 s, not on the first sample.
  EXPECT_GT(rejected, 450);
  EXPECT_LT(rejected, 490);
}

TEST(MagneticHeadingGate, TheSignOfTheInnovationDoesNotMatterAndItWrapsAcrossPi) {
  MagneticHeadingGate g;
  EXPECT_TRUE(feed(g, -8.0 * kDegToRad, 5.0).reject);
  MagneticHeadingGate h;
  feed(h, 179.0 * kDegToRad, 5.0);
  // From +179 to -179 deg is 2 deg, not 358: the average stays near +-180.
  const MagneticHeadingGateResult r = feed(h, -179.0 * kDegToRad, 0.5);
  EXPECT_GT(std::abs(r.innovation_rad), 178.0 * kDegToRad);
}

TEST(MagneticHeadingGate, TheFiltersGrownUncertaintyWidensTheAllowance) {
  MagneticHeadingGate g;
  const double settled = std::pow(1.0 * kDegToRad, 2);
  feed(g, 0.0, 1.0, nullptr, settled);
  // The variance grows by (2 deg)^2 above its settled (1 deg)^2 in one step: 3 x 2 deg more,
  // 8.5 deg in all; a 6 deg innovation passes.
  const double grown = settled + std::pow(2.0 * kDegToRad, 2);
  MagneticHeadingGateResult r = g.update(6.0 * kDegToRad, grown, kStill, kDt);
  EXPECT_FALSE(r.reject);
  const double tau = MagneticHeadingGate::Params{}.settled_variance_tau_s;
  const double creep = (1.0 - std::exp(-kDt / tau)) * (grown - settled);
  EXPECT_NEAR(r.allowance_rad, 2.5 * kDegToRad + 3.0 * std::sqrt(grown - settled - creep), 1e-12);
  // A variance that stays up becomes the settled value, slowly (120 s): after 10 s the allowance
  // has narrowed a little; after 10 min it is back near the base.
  r = feed(g, 0.0, 10.0, nullptr, grown);
  EXPECT_LT(r.allowance_rad, 8.4 * kDegToRad);
  EXPECT_GT(r.allowance_rad, 8.0 * kDegToRad);
  r = feed(g, 0.0, 600.0, nullptr, grown);
  EXPECT_LT(r.allowance_rad, 3.0 * kDegToRad);
  // It follows a smaller variance at once: the allowance is the base, and growing from there
  // counts from there.
  r = g.update(0.0, 0.5 * settled, kStill, kDt);
  EXPECT_NEAR(r.allowance_rad, 2.5 * kDegToRad, 1e-12);
  r = g.update(0.0, settled, kStill, kDt);
  EXPECT_NEAR(r.allowance_rad, (2.5 + 3.0 * std::sqrt(0.5)) * kDegToRad, 1e-4 * kDegToRad);
}

TEST(MagneticHeadingGate, AVarianceSettledFromTheStartAddsNothing) {
  // A filter that starts uncertain is not a grown uncertainty: the first variance is the settled
  // one, so the allowance is the base and a 6 deg innovation is rejected.
  MagneticHeadingGate g;
  const MagneticHeadingGateResult r =
      feed(g, 6.0 * kDegToRad, 5.0, nullptr, std::pow(2.0 * kDegToRad, 2));
  EXPECT_TRUE(r.reject);
  EXPECT_LT(r.allowance_rad, 2.8 * kDegToRad);
  // reset() forgets the settled value.
  g.reset();
  EXPECT_FALSE(g.state().have_settled);
}

TEST(MagneticHeadingGate, TurningWhileRejectingReopensTheGate) {
  // A hand-held module turning at 4 rad/s: the gyro's scale error (1 % of the angle) may have
  // moved the heading by 6 deg after 1.5 s of rejection, so the gate lets the field back in.
  MagneticHeadingGate g;
  const Eigen::Vector3d fast(0.0, 0.0, 4.0);
  int rejected = 0;
  const MagneticHeadingGateResult r = feed(g, 8.0 * kDegToRad, 10.0, &rejected, 0.0, fast);
  EXPECT_FALSE(r.reject);
  EXPECT_GT(rejected, 0);
  EXPECT_LT(rejected, 300);
  // Standing still the same innovation stays rejected.
  MagneticHeadingGate still;
  EXPECT_TRUE(feed(still, 8.0 * kDegToRad, 10.0).reject);
}

TEST(MagneticHeadingGate, RejectionIsBoundedAndTheBudgetRecovers) {
  MagneticHeadingGate::Params p;
  p.max_rejection_time_s = 5.0;
  MagneticHeadingGate g(p);
  int rejected = 0;
  const MagneticHeadingGateResult r = feed(g, 10.0 * kDegToRad, 20.0, &rejected);
  EXPECT_FALSE(r.reject);  // past the bound: used again
  EXPECT_NEAR(rejected * kDt, 5.0, 0.05);
  // Back within the allowance (after the average's ~3 s of decay) for 12 s recovers 24 s of
  // budget (factor 2), more than the 20 s spent: rejects again.
  feed(g, 0.0, 15.0);
  EXPECT_TRUE(feed(g, 10.0 * kDegToRad, 3.0).reject);
}

TEST(MagneticHeadingGate, HoldKeepsTheAverageAndCountsTheTurn) {
  MagneticHeadingGate g;
  feed(g, 0.5 * kDegToRad, 5.0);
  for (int i = 0; i < 500; ++i) g.hold(Eigen::Vector3d(0.0, 0.0, 1.0), kDt);  // 5 s at 1 rad/s
  EXPECT_NEAR(g.state().innovation, 0.5 * kDegToRad, 1e-3 * kDegToRad);
  // 5 rad less the turn rate's 0.5 s low-pass lag.
  EXPECT_NEAR(g.state().rotation_rejected, 4.5, 0.05);
}

TEST(MagneticHeadingGate, WithoutAGyroscopeOrAHeadingItDoesNothing) {
  MagneticHeadingGate g;
  const Eigen::Vector3d no_gyro = Eigen::Vector3d::Constant(std::nan(""));
  EXPECT_FALSE(feed(g, 30.0 * kDegToRad, 5.0, nullptr, 0.0, no_gyro).reject);
  EXPECT_FALSE(feed(g, std::nan(""), 5.0).reject);
  MagneticHeadingGate::Params off;
  off.enabled = false;
  MagneticHeadingGate h(off);
  EXPECT_FALSE(feed(h, 30.0 * kDegToRad, 5.0).reject);
}
