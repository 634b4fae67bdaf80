// FusionCore (one sensor's live fusion without DDS) and LiveInputCheck (the time rules and value
// checks every live core applies): ordering, one heading per step, hostile samples refused and
// counted without touching the filter, staleness and its republished heading.
#include "ecompass/fusion/fusion_core.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "ecompass/fusion/heading_flags.hpp"
#include "ecompass/fusion/input_check.hpp"

using namespace ecompass::fusion;

namespace {

constexpr std::int64_t kSecond = 1'000'000'000;
constexpr std::int64_t kT0 = 1'765'000'000 * kSecond;  // Dec 2025
using Clock = FusionCore::Clock;

// A still, level module pointing at `heading_deg` (magnetic): field 20 uT north, 45 uT down.
Eigen::Vector3d mag_at(double heading_deg) {
  const double psi = heading_deg * M_PI / 180.0;
  return {20.0 * std::cos(psi), -20.0 * std::sin(psi), 45.0};
}
const Eigen::Vector3d kLevel(0, 0, -9.81);

struct Emitted {
  AttitudeEstimate estimate;
  std::uint32_t flags;
};

struct Rig {
  std::vector<Emitted> headings;
  std::vector<std::string> notices;
  FusionCore core;
  Clock::time_point now = Clock::time_point() + std::chrono::hours(1);
  explicit Rig(FusionCoreParams params = {})
      : core(
            params,
            [this](const AttitudeEstimate& e, std::uint32_t f) {
              headings.push_back({e, f});
            },
            [this](bool, const std::string& text) { notices.push_back(text); }) {}
  // One time step of all three inputs, 10 ms apart, released at once.
  void step(int i, double heading_deg = 120.0) {
    const std::int64_t t = kT0 + i * kSecond / 100;
    now += std::chrono::milliseconds(10);
    core.push({Input::kGyro, t, Eigen::Vector3d::Zero()}, t, now);
    core.push({Input::kAccel, t, kLevel}, t, now);
    core.push({Input::kMag, t, mag_at(heading_deg)}, t, now);
    core.release(now);
  }
};

}  // namespace

TEST(LiveInputCheck, StampRangeIsInclusiveAndRule4AllowsSixtySeconds) {
  LiveInputCheck c({}, {10.0});
  const Eigen::Vector3d v(1, 2, 3);
  const std::int64_t wall = kMaxStampNs;  // a host clock at the end of the range
  EXPECT_EQ(c.check(0, kMinStampNs, v, wall), InputVerdict::kAccepted);
  EXPECT_EQ(c.check(0, kMaxStampNs, v, wall), InputVerdict::kAccepted);
  c.reset_streams();
  EXPECT_EQ(c.check(0, -1, v, wall), InputVerdict::kTimeOutOfRange);
  EXPECT_EQ(c.check(0, kMaxStampNs + 1, v, wall), InputVerdict::kTimeOutOfRange);
  EXPECT_EQ(c.check(0, INT64_MIN, v, wall), InputVerdict::kTimeOutOfRange);
  LiveInputCheck f({}, {10.0});
  EXPECT_EQ(f.check(0, kT0 + 60 * kSecond, v, kT0), InputVerdict::kAccepted);
  EXPECT_EQ(f.check(0, kT0 + 60 * kSecond + 1 + 1, v, kT0), InputVerdict::kTimeInFuture);
  EXPECT_EQ(f.rejections().time_in_future, 1u);
  EXPECT_EQ(c.rejections().time_out_of_range, 3u);
}

TEST(LiveInputCheck, StampsStrictlyIncreasePerStreamAndValuesMustBeFiniteAndPlausible) {
  LiveInputCheck c({}, {10.0, 10.0});
  const Eigen::Vector3d v(1, 2, 3);
  bool first = false;
  EXPECT_EQ(c.check(0, kT0, v, kT0), InputVerdict::kAccepted);
  EXPECT_EQ(c.check(0, kT0, v, kT0, &first), InputVerdict::kTimeNotIncreasing);
  EXPECT_TRUE(first);
  EXPECT_EQ(c.check(0, kT0 - 1, v, kT0, &first), InputVerdict::kTimeNotIncreasing);
  EXPECT_FALSE(first) << "warned once per reason";
  EXPECT_EQ(c.check(1, kT0, v, kT0), InputVerdict::kAccepted)
      << "the other stream has its own order";
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(c.check(0, kT0 + 1, {std::nan(""), 0, 0}, kT0), InputVerdict::kNonFinite);
  EXPECT_EQ(c.check(0, kT0 + 1, {0, inf, 0}, kT0), InputVerdict::kNonFinite);
  EXPECT_EQ(c.check(0, kT0 + 1, {0, 0, 1e308}, kT0), InputVerdict::kValueOutOfRange);
  EXPECT_EQ(c.check(0, kT0 + 1, {0, 0, -10.5}, kT0), InputVerdict::kValueOutOfRange);
  EXPECT_EQ(c.check(0, kT0 + 1, v, kT0), InputVerdict::kAccepted)
      << "a refusal does not move the stream";
  const auto& r = c.rejections();
  EXPECT_EQ(r.time_not_increasing, 2u);
  EXPECT_EQ(r.non_finite, 2u);
  EXPECT_EQ(r.value_out_of_range, 2u);
  EXPECT_EQ(r.total(), 6u);
}

TEST(FusionCore, OneHeadingPerTimeStepAsTheEstimatorGivesIt) {
  Rig rig;
  AttitudeEstimator direct;
  std::vector<double> expected;
  for (int i = 0; i < 300; ++i) {
    rig.step(i);
    const std::int64_t t = kT0 + i * kSecond / 100;
    direct.update_gyro(t, Eigen::Vector3d::Zero());
    direct.update_accel(t, kLevel);
    direct.update_mag(t, mag_at(120.0));
    if (direct.estimate().valid) expected.push_back(direct.estimate().magnetic_heading_deg);
  }
  rig.core.flush(rig.now);
  ASSERT_EQ(rig.headings.size(), expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) {
    EXPECT_DOUBLE_EQ(rig.headings[i].estimate.magnetic_heading_deg, expected[i]) << i;
  }
  EXPECT_NEAR(rig.headings.back().estimate.magnetic_heading_deg, 120.0, 1.0);
  EXPECT_EQ(rig.core.counters().headings_out, expected.size());
  EXPECT_EQ(rig.headings.back().flags & kFlagStaleInput, 0u);
}

TEST(FusionCore, HostileSamplesAreRefusedCountedAndNeverReachTheFilter) {
  Rig rig;
  for (int i = 0; i < 200; ++i) rig.step(i);
  const auto before = rig.core.estimate();
  const std::size_t headings = rig.headings.size();
  const std::int64_t t = kT0 + 200 * kSecond / 100;
  const double inf = std::numeric_limits<double>::infinity();
  const FusionSample hostile[] = {
      {Input::kMag, t, {std::nan(""), 0, 0}},
      {Input::kMag, t, {inf, 0, 0}},
      {Input::kAccel, t, {1e308, 0, 0}},
      {Input::kGyro, t, {0, 0, 1e308}},
      {Input::kMag, -5, mag_at(0)},
      {Input::kMag, INT64_MIN, mag_at(0)},
      {Input::kAccel, kT0, kLevel},                  // not increasing: a replay
      {Input::kMag, t + 3600 * kSecond, mag_at(0)},  // an hour ahead of the host's clock
  };
  for (const auto& s : hostile) EXPECT_NE(rig.core.push(s, t, rig.now), InputVerdict::kAccepted);
  rig.core.release(rig.now);
  EXPECT_EQ(rig.headings.size(), headings) << "no heading from refused samples";
  EXPECT_DOUBLE_EQ(rig.core.estimate().magnetic_heading_deg, before.magnetic_heading_deg);
  const auto r = rig.core.counters().rejected;
  EXPECT_EQ(r.non_finite, 2u);
  EXPECT_EQ(r.value_out_of_range, 2u);
  EXPECT_EQ(r.time_out_of_range, 2u);
  EXPECT_EQ(r.time_not_increasing, 1u);
  EXPECT_EQ(r.time_in_future, 1u);
  // The future stamp did not poison the stream: the next honest sample is taken.
  for (int i = 200; i < 220; ++i) rig.step(i);
  EXPECT_GT(rig.headings.size(), headings);
  EXPECT_TRUE(std::isfinite(rig.headings.back().estimate.magnetic_heading_deg));
  EXPECT_EQ(rig.headings.back().flags & kFlagSampleSkipped, 0u)
      << "NaN never reached the estimator";
}

// Samples the sensor flagged saturated (SAMPLE_FLAG_SATURATED): a clipped field or specific
// force pointing elsewhere is counted and never reaches the filter, so the heading holds; the
// gyroscope's are used (a clipped rate still turns the right way).
TEST(FusionCore, SaturatedMagnetometerAndAccelerometerSamplesAreNotUsed) {
  Rig rig;
  for (int i = 0; i < 300; ++i) rig.step(i);
  ASSERT_NEAR(rig.headings.back().estimate.magnetic_heading_deg, 120.0, 1.0);
  const std::size_t headings = rig.headings.size();
  for (int i = 300; i < 600; ++i) {
    const std::int64_t t = kT0 + i * kSecond / 100;
    rig.now += std::chrono::milliseconds(10);
    rig.core.push({Input::kGyro, t, Eigen::Vector3d::Zero(), true, true}, t, rig.now);
    rig.core.push({Input::kAccel, t, Eigen::Vector3d(9.81, 0, 0), true, true}, t, rig.now);
    rig.core.push({Input::kMag, t, mag_at(0.0), true, true}, t, rig.now);
    rig.core.release(rig.now);
  }
  EXPECT_EQ(rig.core.counters().saturated, 600u);
  EXPECT_GT(rig.headings.size(), headings) << "the gyroscope still steps the filter";
  EXPECT_NEAR(rig.headings.back().estimate.magnetic_heading_deg, 120.0, 1.0);
  EXPECT_NEAR(rig.headings.back().estimate.pitch_deg, 0.0, 1.0);
}

TEST(FusionCore, ASilentInputIsStaleAndTheLastHeadingIsRepublishedFlagged) {
  FusionCoreParams params;
  params.stale_after_s = 0.5;
  Rig rig(params);
  for (int i = 0; i < 100; ++i) rig.step(i);
  const std::size_t n = rig.headings.size();
  rig.core.check_stale(rig.now + std::chrono::milliseconds(100));
  EXPECT_EQ(rig.headings.size(), n) << "not stale yet";
  rig.core.check_stale(rig.now + std::chrono::milliseconds(600));
  ASSERT_EQ(rig.headings.size(), n + 1);
  EXPECT_NE(rig.headings.back().flags & kFlagStaleInput, 0u);
  EXPECT_DOUBLE_EQ(rig.headings.back().estimate.magnetic_heading_deg,
                   rig.headings[n - 1].estimate.magnetic_heading_deg);
  EXPECT_EQ(rig.core.stale_inputs(), "gyro,accel,mag");
  EXPECT_EQ(rig.core.counters().stale_events, 3u);
  rig.core.check_stale(rig.now + std::chrono::milliseconds(700));
  EXPECT_EQ(rig.headings.size(), n + 1) << "republished at most once per stale_after";
  rig.core.check_stale(rig.now + std::chrono::milliseconds(1200));
  EXPECT_EQ(rig.headings.size(), n + 2);
  rig.now += std::chrono::milliseconds(1200);
  for (int i = 100; i < 110; ++i) rig.step(i);
  EXPECT_FALSE(rig.core.any_stale());
  EXPECT_EQ(rig.headings.back().flags & kFlagStaleInput, 0u);
  EXPECT_NE(std::find(rig.notices.begin(), rig.notices.end(), "input mag is back"),
            rig.notices.end());
}

TEST(FusionCore, LostLivelinessMakesAnInputStaleAtOnce) {
  Rig rig;
  for (int i = 0; i < 100; ++i) rig.step(i);
  rig.core.check_stale(rig.now, {false, false, true});
  EXPECT_EQ(rig.core.stale_inputs(), "mag");
  EXPECT_NE(rig.headings.back().flags & kFlagStaleInput, 0u);
}

TEST(FusionCore, AnUncalibratedMagnetometerFlagsTheHeading) {
  Rig rig;
  for (int i = 0; i < 100; ++i) {
    const std::int64_t t = kT0 + i * kSecond / 100;
    rig.now += std::chrono::milliseconds(10);
    rig.core.push({Input::kGyro, t, Eigen::Vector3d::Zero()}, t, rig.now);
    rig.core.push({Input::kAccel, t, kLevel}, t, rig.now);
    rig.core.push({Input::kMag, t, mag_at(120.0), false}, t, rig.now);
    rig.core.release(rig.now);
  }
  ASSERT_FALSE(rig.headings.empty());
  EXPECT_NE(rig.headings.back().flags & kFlagUncalibrated, 0u);
  for (int i = 100; i < 110; ++i) rig.step(i);
  EXPECT_EQ(rig.headings.back().flags & kFlagUncalibrated, 0u);
}

TEST(FusionCore, AFilterWhoseStateStopsBeingFiniteIsRestartedNeverPublished) {
  // A gyro noise density of 1e10 rad/sqrt(s) (a user's typo for 1e-10?) makes the EKF's
  // covariance overflow within a few steps.
  FusionCoreParams params;
  params.estimator.filter = FilterKind::kEkf;
  params.estimator.orientation.gyro_noise_density = 1e10;
  Rig rig(params);
  for (int i = 0; i < 300; ++i) rig.step(i);
  EXPECT_GT(rig.core.counters().filter_resets, 0u);
  for (const Emitted& h : rig.headings) {
    EXPECT_TRUE(h.estimate.orientation.coeffs().allFinite());
    EXPECT_TRUE(std::isfinite(h.estimate.heading_sigma_deg));
  }
  bool told = false;
  for (const std::string& n : rig.notices) told |= n.find("non-finite") != std::string::npos;
  EXPECT_TRUE(told);
  // With the default density the same steps never restart it.
  Rig sane;
  for (int i = 0; i < 300; ++i) sane.step(i);
  EXPECT_EQ(sane.core.counters().filter_resets, 0u);
  EXPECT_FALSE(sane.headings.empty());
}
