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

// Feeds a constant innovation for `seconds`; returns the last result and counts rejections.
MagneticHeadingGateResult feed(MagneticHeadingGate& g, double innovation, double seconds,
                               int* rejected = nullptr, double sigma = 0.0,
                               const Eigen::Vector3d& rate = kStill) {
  MagneticHeadingGateResult r;
  const int n = static_cast<int>(std::lround(seconds / kDt));
  for (int i = 0; i < n; ++i) {
    r = g.update(innovation, sigma, rate, kDt);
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
  // 3 sigma of 2 deg grown: 8.5 deg in all; a 6 deg innovation passes.
  const MagneticHeadingGateResult r = feed(g, 6.0 * kDegToRad, 10.0, nullptr, 2.0 * kDegToRad);
  EXPECT_FALSE(r.reject);
  EXPECT_NEAR(r.allowance_rad, 8.5 * kDegToRad, 1e-9);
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
