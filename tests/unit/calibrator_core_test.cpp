// CalibratorCore (one sensor's live calibration without DDS): accelerometer pairing, acceptance
// and sequence numbers, commands, resume from and saves to its store, a fixed calibration, and
// hostile samples refused and counted without reaching the fit.
#include "ecompass/calibration/calibrator_core.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <optional>
#include <vector>

#include "background_worker.hpp"
#include "calibration_sim.hpp"
#include "ecompass/calibration/calibration_state_file.hpp"

using namespace ecompass::calibration;
using namespace ecompass::calibration::testing;
using ecompass::fusion::InputVerdict;

namespace {

constexpr std::int64_t kSecond = 1'000'000'000;
constexpr std::int64_t kT0 = 1'765'000'000 * kSecond;

// A store in memory: what was saved, and what a load returns.
struct MemoryStore {
  std::optional<std::string> saved_json;
  int saves = 0, loads = 0;
  bool failing = false;  // every save fails (a state path that cannot be written)
  std::optional<std::string> before_reset;  // the copy RESET keeps
  bool copy_fails = false;                  // keeping that copy fails
  CalibratorStore store() {
    return {[this](const OnlineCalibrator::Params& p) -> ecompass::Expected<OnlineCalibrator> {
              ++loads;
              if (!saved_json) return ecompass::Unexpected("memory: no saved state");
              auto c = ecompass::calibration::calibrator_state_from_json(*saved_json, p);
              if (!c) return ecompass::Unexpected("memory: corrupt: " + c.error());
              return *std::move(c);
            },
            [this](const OnlineCalibrator& c) -> ecompass::Expected<void> {
              if (failing) return ecompass::Unexpected("memory: cannot create temporary file");
              ++saves;
              saved_json = ecompass::calibration::calibrator_state_to_json(c);
              return ecompass::Expected<void>();
            },
            "memory",
            [this]() -> ecompass::Expected<std::string> {
              if (copy_fails) return ecompass::Unexpected("memory: disk full");
              if (!saved_json) return std::string();
              before_reset = saved_json;
              return std::string("memory.before-reset");
            }};
  }
};

struct Rig {
  MemoryStore memory;
  std::vector<PublishedCalibration> published;
  std::vector<std::string> notices, errors;
  int withdrawn = 0;
  CalibratorCore core;
  explicit Rig(CalibratorCore::Start start = CalibratorCore::Start::kResume, MemoryStore m = {})
      : memory(std::move(m)),
        core(
            {}, memory.store(), [this](const PublishedCalibration& c) { published.push_back(c); },
            [this](CalibratorCore::Level level, const std::string& t) {
              notices.push_back(t);
              if (level == CalibratorCore::Level::kError) errors.push_back(t);
            },
            start) {
    core.withdraw_with([this] { ++withdrawn; });
  }
};

SimCase tumble() {
  SimCase c = random_case(4, Coverage::kSphere);
  c.samples = 1500;
  return c;
}

// Feeds the tumble at 50 Hz, accelerometer 10 ms before each magnetometer sample.
void feed(CalibratorCore& core, const SimCase& c, std::int64_t t0 = kT0) {
  const SimData d = simulate(c);
  for (std::size_t i = 0; i < d.mag.size(); ++i) {
    const std::int64_t t = t0 + static_cast<std::int64_t>(i) * kSecond / 50;
    core.on_accel(t - kSecond / 100, d.accel[i], t);
    core.on_mag(t, d.mag[i], t);
  }
}

}  // namespace

TEST(CalibratorCore, AcceptsAFitPublishesItAndCorrectsTheFollowingSamples) {
  Rig rig(CalibratorCore::Start::kReset);
  const SimCase c = tumble();
  feed(rig.core, c);
  ASSERT_FALSE(rig.published.empty());
  EXPECT_EQ(rig.published.front().seq, 1u);
  for (std::size_t i = 1; i < rig.published.size(); ++i) EXPECT_EQ(rig.published[i].seq, i + 1);
  EXPECT_LT((rig.published.back().hard_iron_uT - c.hard_iron_uT).norm(), 0.05 * c.field_uT);
  EXPECT_GT(rig.memory.saves, 0) << "an acceptance is saved at once";
  const auto raw = simulate(c).mag[10];
  const auto out = rig.core.on_mag(kT0 + 1000 * kSecond, raw, kT0 + 1000 * kSecond);
  EXPECT_EQ(out.verdict, InputVerdict::kAccepted);
  EXPECT_EQ(out.calibration_seq, rig.published.back().seq);
  EXPECT_NEAR(out.field_uT.norm(), rig.published.back().field_uT, 0.05 * c.field_uT);
  // Gravity paired 10 ms apart: the fit knows the dip.
  EXPECT_NEAR(rig.published.back().dip_deg, c.dip_deg, 3.0);
}

TEST(CalibratorCore, PairsTheAccelerometerOnlyWithinThePairingWindow) {
  Rig rig(CalibratorCore::Start::kReset);
  rig.core.on_accel(kT0, {0, 0, -9.8}, kT0);
  rig.core.on_mag(kT0 + 40'000'000, {10, 20, 30}, kT0);     // 40 ms: paired
  rig.core.on_mag(kT0 + 200'000'000, {-30, 20, -10}, kT0);  // 200 ms: not
  const auto& buffer = rig.core.calibrator().buffer();
  ASSERT_EQ(buffer.size(), 2u);
  EXPECT_TRUE(buffer[0].accel_mps2.allFinite());
  EXPECT_FALSE(buffer[1].accel_mps2.allFinite());
}

TEST(CalibratorCore, CommandsResetStartNewAndReload) {
  Rig rig(CalibratorCore::Start::kReset);
  feed(rig.core, tumble());
  ASSERT_TRUE(rig.core.active());
  const std::uint64_t seq = rig.core.active()->seq;
  const std::string saved = *rig.memory.saved_json;

  rig.core.on_command(CalibratorCommand::kStartNew);
  EXPECT_TRUE(rig.core.active()) << "the current calibration stays until a new one is accepted";
  EXPECT_EQ(rig.core.calibrator().buffer().size(), 0u);

  rig.core.on_command(CalibratorCommand::kReset);
  EXPECT_FALSE(rig.core.active());
  EXPECT_EQ(rig.core.on_mag(kT0 + 2000 * kSecond, {1, 2, 3}, kT0 + 2000 * kSecond).calibration_seq,
            0u);

  rig.memory.saved_json = saved;  // the state file still holds the fit
  const std::size_t before = rig.published.size();
  rig.core.on_command(CalibratorCommand::kReload);
  ASSERT_TRUE(rig.core.active());
  EXPECT_EQ(rig.core.active()->seq, seq + 1) << "a reloaded calibration is a new one on the wire";
  EXPECT_EQ(rig.published.size(), before + 1);
  EXPECT_EQ(rig.core.counters().commands, 3u);
  EXPECT_NE(std::find_if(rig.notices.begin(), rig.notices.end(),
                         [](const std::string& n) {
                           return n.rfind("command: reset (no calibration)", 0) == 0;
                         }),
            rig.notices.end());
}

// A RELOAD of an unusable saved state (truncated, corrupt, missing) is refused: the calibration
// in force, its sequence and the buffer stay, the error names the state and why, it is counted,
// and "reloaded" is not claimed. (It used to start clean: the running calibration was lost and
// the file rewritten empty.) The state in force is saved again.
TEST(CalibratorCore, AReloadOfAnUnusableStateIsRefusedAndKeepsTheCalibration) {
  Rig rig(CalibratorCore::Start::kReset);
  feed(rig.core, tumble());
  ASSERT_TRUE(rig.core.active());
  const auto before = *rig.core.active();
  const std::size_t kept = rig.core.calibrator().buffer().size();
  for (const std::optional<std::string>& bad :
       {std::optional<std::string>(rig.memory.saved_json->substr(0, 100)),
        std::optional<std::string>("{\"format\":\"ecompass-online-calibrator\"}"),
        std::optional<std::string>()}) {
    rig.memory.saved_json = bad;
    const std::size_t published = rig.published.size(), errors = rig.errors.size();
    const auto counted = rig.core.counters().command_errors;
    rig.core.on_command(CalibratorCommand::kReload);
    ASSERT_TRUE(rig.core.active()) << "the calibration in force was dropped";
    EXPECT_EQ(rig.core.active()->seq, before.seq);
    EXPECT_EQ(rig.core.active()->hard_iron_uT, before.hard_iron_uT);
    EXPECT_EQ(rig.core.calibrator().buffer().size(), kept);
    EXPECT_EQ(rig.published.size(), published) << "nothing new to publish";
    EXPECT_EQ(rig.core.counters().command_errors, counted + 1);
    ASSERT_EQ(rig.errors.size(), errors + 1);
    EXPECT_NE(rig.errors.back().find("command: reload refused: memory: "), std::string::npos)
        << rig.errors.back();
    EXPECT_EQ(
        std::count_if(rig.notices.begin(), rig.notices.end(),
                      [](const std::string& n) { return n.find("reloaded") != std::string::npos; }),
        0);
    // The store holds the state in force again, not an empty one.
    ASSERT_TRUE(rig.memory.saved_json);
    auto saved = calibrator_state_from_json(*rig.memory.saved_json, {});
    ASSERT_TRUE(saved.has_value()) << saved.error();
    EXPECT_TRUE(saved->has_calibration());
  }
  // A usable state still reloads.
  rig.core.on_command(CalibratorCommand::kReload);
  EXPECT_EQ(rig.core.active()->seq, before.seq + 1);
  EXPECT_EQ(rig.errors.size(), 3u);
}

// RESET keeps the saved state aside first (restorable by hand, the notice says where) and
// withdraws the published calibration; a reset whose copy cannot be made is refused.
TEST(CalibratorCore, AResetKeepsThePreviousStateAsideAndWithdrawsTheCalibration) {
  Rig rig(CalibratorCore::Start::kReset);
  feed(rig.core, tumble());
  ASSERT_TRUE(rig.core.active());
  rig.core.flush();
  const std::string saved = *rig.memory.saved_json;

  rig.memory.copy_fails = true;
  rig.core.on_command(CalibratorCommand::kReset);
  EXPECT_TRUE(rig.core.active()) << "a reset that cannot keep the previous state changes nothing";
  EXPECT_EQ(rig.withdrawn, 0);
  EXPECT_EQ(*rig.memory.saved_json, saved);
  ASSERT_EQ(rig.errors.size(), 1u);
  EXPECT_NE(rig.errors[0].find("reset refused: memory: disk full"), std::string::npos)
      << rig.errors[0];
  EXPECT_EQ(rig.core.counters().command_errors, 1u);

  rig.memory.copy_fails = false;
  rig.core.on_command(CalibratorCommand::kReset);
  EXPECT_FALSE(rig.core.active());
  EXPECT_EQ(rig.withdrawn, 1) << "the published calibration is withdrawn";
  ASSERT_TRUE(rig.memory.before_reset);
  EXPECT_EQ(*rig.memory.before_reset, saved) << "the copy holds the state before the reset";
  EXPECT_NE(std::find(rig.notices.begin(), rig.notices.end(),
                      "command: reset (no calibration); the previous state is kept as "
                      "memory.before-reset (to restore it: stop the calibrator, rename it to "
                      "memory)"),
            rig.notices.end());
  auto now = calibrator_state_from_json(*rig.memory.saved_json, {});
  ASSERT_TRUE(now.has_value());
  EXPECT_FALSE(now->has_calibration()) << "the state saved after the reset is empty";
  rig.core.on_command(CalibratorCommand::kReset);
  EXPECT_EQ(rig.withdrawn, 1) << "nothing published: nothing to withdraw";
}

TEST(CalibratorCore, ResumesTheSavedCalibrationWithItsSequence) {
  Rig first(CalibratorCore::Start::kReset);
  feed(first.core, tumble());
  ASSERT_TRUE(first.core.active());
  first.core.flush();
  Rig resumed(CalibratorCore::Start::kResume, first.memory);
  ASSERT_TRUE(resumed.core.active());
  EXPECT_EQ(resumed.core.active()->seq, first.core.active()->seq);
  EXPECT_EQ(resumed.core.active()->hard_iron_uT, first.core.active()->hard_iron_uT);
  EXPECT_TRUE(resumed.published.empty()) << "published only when asked";
  resumed.core.publish_current();
  EXPECT_EQ(resumed.published.size(), 1u);
  Rig reset(CalibratorCore::Start::kReset, first.memory);
  EXPECT_FALSE(reset.core.active());
}

TEST(CalibratorCore, SavesAChangedStateAtMostEverySavePeriodAndAtStop) {
  Rig rig(CalibratorCore::Start::kReset);
  rig.core.on_mag(kT0, {10, 20, 30}, kT0);
  const auto now = CalibratorCore::Clock::now();
  rig.core.save_if_due(now);
  EXPECT_EQ(rig.memory.saves, 0) << "within the save period";
  rig.core.save_if_due(now + std::chrono::seconds(11));
  EXPECT_EQ(rig.memory.saves, 1);
  rig.core.save_if_due(now + std::chrono::seconds(30));
  EXPECT_EQ(rig.memory.saves, 1) << "unchanged: not saved again";
  rig.core.on_mag(kT0 + kSecond, {-30, 20, -10}, kT0);
  rig.core.flush();
  EXPECT_EQ(rig.memory.saves, 2);
}

TEST(CalibratorCore, AFixedCalibrationCorrectsWithoutRefitsAndIgnoresCommands) {
  PublishedCalibration fixed;
  fixed.seq = 1;
  fixed.hard_iron_uT = {10, 0, 0};
  fixed.field_uT = 50;
  std::vector<PublishedCalibration> published;
  CalibratorCore core({}, fixed, [&](const PublishedCalibration& c) { published.push_back(c); },
                      {});
  core.publish_current();
  ASSERT_EQ(published.size(), 1u);
  feed(core, tumble());
  EXPECT_EQ(published.size(), 1u) << "no refits";
  core.on_command(CalibratorCommand::kReset);
  ASSERT_TRUE(core.active());
  const auto out = core.on_mag(kT0 + 5000 * kSecond, {15, 1, 2}, kT0 + 5000 * kSecond);
  EXPECT_EQ(out.field_uT, Eigen::Vector3d(5, 1, 2));
  EXPECT_EQ(out.calibration_seq, 1u);
}

TEST(CalibratorCore, HostileSamplesAreRefusedCountedAndNeverFitted) {
  Rig rig(CalibratorCore::Start::kReset);
  const double inf = std::numeric_limits<double>::infinity();
  const std::int64_t t = kT0;
  EXPECT_EQ(rig.core.on_mag(t, {10, 20, 30}, t).verdict, InputVerdict::kAccepted);
  EXPECT_EQ(rig.core.on_mag(t + 1, {std::nan(""), 0, 0}, t).verdict, InputVerdict::kNonFinite);
  EXPECT_EQ(rig.core.on_mag(t + 1, {0, -inf, 0}, t).verdict, InputVerdict::kNonFinite);
  EXPECT_EQ(rig.core.on_mag(t + 1, {1e308, 0, 0}, t).verdict, InputVerdict::kValueOutOfRange);
  EXPECT_EQ(rig.core.on_mag(-1, {1, 2, 3}, t).verdict, InputVerdict::kTimeOutOfRange);
  EXPECT_EQ(rig.core.on_mag(t, {-30, 20, -10}, t).verdict, InputVerdict::kTimeNotIncreasing);
  EXPECT_EQ(rig.core.on_mag(t + 61 * kSecond, {-30, 20, -10}, t).verdict,
            InputVerdict::kTimeInFuture);
  EXPECT_EQ(rig.core.on_accel(t, {1e308, 0, 0}, t), InputVerdict::kValueOutOfRange);
  EXPECT_EQ(rig.core.calibrator().buffer().size(), 1u)
      << "only the honest sample was offered to the fit";
  const auto c = rig.core.counters();
  EXPECT_EQ(c.mag_in, 7u);
  EXPECT_EQ(c.calibrated_out, 1u);
  EXPECT_EQ(c.refused.non_finite, 2u);
  EXPECT_EQ(c.refused.value_out_of_range, 2u);
  EXPECT_EQ(c.refused.time_out_of_range, 1u);
  EXPECT_EQ(c.refused.time_not_increasing, 1u);
  EXPECT_EQ(c.refused.time_in_future, 1u);
  // The future stamp did not move the stream: the next honest sample is taken.
  EXPECT_EQ(rig.core.on_mag(t + kSecond, {-30, 20, -10}, t + kSecond).verdict,
            InputVerdict::kAccepted);
}

// A sample its sensor flagged saturated is corrected and passed on, never fitted: its clipped
// field lies inside the true ellipsoid and would pull the fit.
TEST(CalibratorCore, ASaturatedSampleIsPassedOnButNeverFitted) {
  Rig rig(CalibratorCore::Start::kReset);
  const std::int64_t t = kT0;
  EXPECT_EQ(rig.core.on_mag(t, {10, 20, 30}, t).verdict, InputVerdict::kAccepted);
  const auto out = rig.core.on_mag(t + kSecond, {40, 20, 30}, t, true);
  EXPECT_EQ(out.verdict, InputVerdict::kAccepted);
  EXPECT_EQ(out.field_uT, Eigen::Vector3d(40, 20, 30));  // uncalibrated: passed on as it is
  EXPECT_EQ(rig.core.calibrator().buffer().size(), 1u);
  const auto c = rig.core.counters();
  EXPECT_EQ(c.saturated, 1u);
  EXPECT_EQ(c.calibrated_out, 2u);
}

namespace {
// An executor that holds tasks until the test runs them: the worker thread's role, made
// deterministic.
struct HeldTasks {
  std::vector<std::function<void()>> tasks;
  CalibratorCore::Executor executor() {
    return [this](std::function<void()> t) { tasks.push_back(std::move(t)); };
  }
  std::size_t run_all() {
    const std::size_t n = tasks.size();
    auto now = std::move(tasks);
    tasks.clear();
    for (auto& t : now) t();
    return n;
  }
};
}  // namespace

// With an executor the refit and the save leave on_mag at once: the corrected stream goes on
// with the calibration in force (none here) while the fit runs, and the result is applied by the
// next on_mag() or poll() after the task has run.
TEST(CalibratorCore, RefitsAndSavesRunOnTheExecutorAndApplyOnPoll) {
  Rig rig(CalibratorCore::Start::kReset);
  HeldTasks held;
  rig.core.run_background_with(held.executor());
  const SimData d = simulate(tumble());
  std::size_t i = 0;
  for (; i < d.mag.size() && held.tasks.empty(); ++i) {
    const std::int64_t t = kT0 + static_cast<std::int64_t>(i) * kSecond / 50;
    rig.core.on_accel(t - kSecond / 100, d.accel[i], t);
    EXPECT_EQ(rig.core.on_mag(t, d.mag[i], t).calibration_seq, 0u);
  }
  ASSERT_EQ(held.tasks.size(), 1u) << "a refit became due and was handed over";
  // Samples keep flowing, uncalibrated, and no second refit is started while one is pending.
  for (std::size_t k = 0; k < 200 && i < d.mag.size(); ++k, ++i) {
    const std::int64_t t = kT0 + static_cast<std::int64_t>(i) * kSecond / 50;
    rig.core.on_accel(t - kSecond / 100, d.accel[i], t);
    EXPECT_EQ(rig.core.on_mag(t, d.mag[i], t).calibration_seq, 0u);
  }
  EXPECT_EQ(held.tasks.size(), 1u);
  EXPECT_TRUE(rig.published.empty());
  EXPECT_EQ(held.run_all(), 1u);
  EXPECT_TRUE(rig.published.empty()) << "applied by poll, on the caller's thread";
  rig.core.poll();
  ASSERT_EQ(rig.published.size(), 1u);
  EXPECT_EQ(rig.published.front().seq, 1u);
  EXPECT_EQ(rig.memory.saves, 0) << "the acceptance's save is on the executor too";
  ASSERT_EQ(held.tasks.size(), 1u);
  held.run_all();
  rig.core.poll();
  EXPECT_EQ(rig.memory.saves, 1);
  EXPECT_EQ(rig.core.counters().state_saves, 1u);
  const std::int64_t t = kT0 + 5000 * kSecond;
  EXPECT_EQ(rig.core.on_mag(t, d.mag[0], t).calibration_seq, 1u);
}

TEST(CalibratorCore, AResetWhileARefitRunsDiscardsItsResult) {
  Rig rig(CalibratorCore::Start::kReset);
  HeldTasks held;
  rig.core.run_background_with(held.executor());
  const SimData d = simulate(tumble());
  for (std::size_t i = 0; i < d.mag.size() && held.tasks.empty(); ++i) {
    const std::int64_t t = kT0 + static_cast<std::int64_t>(i) * kSecond / 50;
    rig.core.on_accel(t - kSecond / 100, d.accel[i], t);
    rig.core.on_mag(t, d.mag[i], t);
  }
  ASSERT_EQ(held.tasks.size(), 1u);
  rig.core.on_command(CalibratorCommand::kReset);  // its save is queued behind the refit
  held.run_all();
  rig.core.poll();
  EXPECT_TRUE(rig.published.empty()) << "a fit of the buffer before the reset is not accepted";
  EXPECT_FALSE(rig.core.active());
}

// At stop, flush() waits for the work in flight and writes the last state itself.
TEST(CalibratorCore, FlushAppliesWorkInFlightAndSavesInline) {
  Rig rig(CalibratorCore::Start::kReset);
  ecompass::cli::BackgroundWorker worker;  // a real thread, as the component has
  rig.core.run_background_with([&worker](std::function<void()> t) { worker.submit(std::move(t)); });
  feed(rig.core, tumble());
  rig.core.flush();
  ASSERT_TRUE(rig.core.active()) << "the refits ran on the worker and were applied";
  ASSERT_TRUE(rig.memory.saved_json);
  auto resumed = calibrator_state_from_json(*rig.memory.saved_json, OnlineCalibrator::Params{});
  ASSERT_TRUE(resumed);
  EXPECT_EQ(resumed->buffer().size(), rig.core.calibrator().buffer().size())
      << "the saved state is the final one";
  ASSERT_TRUE(resumed->current());
  EXPECT_EQ(resumed->progress().accepted, rig.core.calibrator().progress().accepted);
}

// A state that cannot be saved: flush() says so (the component exits 1 on it and reports the
// health as a warning), the error is kept until a save succeeds, and the warning is not
// repeated at every save period (once, then every tenth failure).
TEST(CalibratorCore, AStateThatCannotBeSavedIsReportedNotLost) {
  MemoryStore failing;
  failing.failing = true;
  Rig rig(CalibratorCore::Start::kReset, failing);
  const auto warnings = [&] {
    int n = 0;
    for (const auto& t : rig.notices)
      n += t.find("cannot create temporary file") != std::string::npos;
    return n;
  };
  auto now = std::chrono::steady_clock::now();
  for (int i = 0; i < 25; ++i) {
    rig.core.on_command(CalibratorCommand::kReset);  // a change, saved at once
    now += std::chrono::seconds(11);
    rig.core.save_if_due(now);
  }
  EXPECT_GE(rig.core.counters().state_save_errors, 25u);
  EXPECT_LE(warnings(), 1 + static_cast<int>(rig.core.counters().state_save_errors / 10));
  EXPECT_GE(warnings(), 2);
  EXPECT_NE(rig.core.save_error().find("cannot create temporary file"), std::string::npos);
  EXPECT_FALSE(rig.core.flush());
  rig.memory.failing = false;
  rig.core.on_command(CalibratorCommand::kReset);
  EXPECT_TRUE(rig.core.save_error().empty());
  EXPECT_TRUE(rig.core.flush());
  EXPECT_TRUE(rig.memory.saved_json);
}
