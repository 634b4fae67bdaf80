// Faults under load (issue 14): each component of a running pipeline is killed with SIGKILL and
// restarted, ECOMPASS_FAULT_ROUNDS times (default 20) in a row. After every restart the headings
// resume (a heading of new data without the stale flag reaches a subscriber), the calibration
// survives (a killed calibrator resumes the calibration it had, also when killed while saving its
// state every 50 ms), and the gap from kill to the first good heading is printed (p50, max).
// Gaps are figures, not pass/fail bounds, apart from a generous resume timeout.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <memory>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "ecompass.h"
#include "process.hpp"

namespace {
using ecompass::test::ChildProcess;
using ecompass::test::read_text;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

int rounds() {
  const char* env = std::getenv("ECOMPASS_FAULT_ROUNDS");
  return env != nullptr && std::atoi(env) > 0 ? std::atoi(env) : 20;
}

double wall_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// Follows `echo heading --csv` output: the newest receive time of a heading computed from data
// newer than `after_s` (its stamp) that is not flagged stale.
class HeadingFollower {
 public:
  explicit HeadingFollower(std::string file) : file_(std::move(file)) {}
  // True once a good heading with stamp > after_s has arrived.
  bool good_heading_after(double after_s) {
    const auto rows = ecompass::test::csv_rows(read_text(file_), "sensor_id");
    for (; headings_ < rows.size(); ++headings_) {
      const auto& row = rows[headings_];
      const double stamp = std::strtod(row.at("stamp_s").c_str(), nullptr);
      const unsigned long flags = std::strtoul(row.at("status_flags").c_str(), nullptr, 10);
      if (stamp > after_s && (flags & ecompass::HEADING_FLAG_STALE_INPUT) == 0) good_ = true;
    }
    return good_;
  }
  void reset() { good_ = false; }
  std::size_t headings() const { return headings_; }

 private:
  std::string file_;
  std::size_t headings_ = 0;  // rows seen
  bool good_ = false;
};

class Faults : public ecompass::test::ProcessTest {
 protected:
  std::vector<std::string> reader_cmd() const {
    return cmd({"reader", "--sim", "tumble", "--sim-duration", "1200", "--speed", "1",
                "--wait-subscribers", "0"});
  }
  std::vector<std::string> calibrator_cmd() const {
    return cmd({"calibrator", "--state", path("state.json"), "--save-period", "0.05"});
  }
  std::vector<std::string> fusion_cmd() const { return cmd({"fusion", "--stale-after", "0.5"}); }

  void start_pipeline() {
    echo_ = std::make_unique<ChildProcess>(cmd({"echo", "heading", "--csv"}), path("echo.txt"));
    calibrator_ = std::make_unique<ChildProcess>(calibrator_cmd(), path("cal0.txt"));
    fusion_ = std::make_unique<ChildProcess>(fusion_cmd(), path("fusion0.txt"));
    reader_ = std::make_unique<ChildProcess>(reader_cmd(), path("reader0.txt"));
    // Wait for a fitted calibration (the tumble covers the sphere within ~20 s) and good headings.
    const auto deadline = Clock::now() + 90s;
    while (Clock::now() < deadline &&
           calibrator_->output().find("calibration #1") == std::string::npos) {
      std::this_thread::sleep_for(100ms);
    }
    ASSERT_NE(calibrator_->output().find("calibration #1"), std::string::npos)
        << calibrator_->output();
    HeadingFollower follower(path("echo.txt"));
    ASSERT_TRUE(wait_good(follower, wall_s(), 30s))
        << echo_->output().substr(0, 2000) << fusion_->output();
  }

  static bool wait_good(HeadingFollower& f, double after_s, std::chrono::seconds timeout) {
    const auto deadline = Clock::now() + timeout;
    while (Clock::now() < deadline) {
      if (f.good_heading_after(after_s)) return true;
      std::this_thread::sleep_for(20ms);
    }
    return f.good_heading_after(after_s);
  }

  // Kills `victim` with SIGKILL `rounds()` times, restarting it each time; returns the gaps (s).
  std::vector<double> kill_and_restart(std::unique_ptr<ChildProcess>& victim,
                                       const std::string& name,
                                       const std::vector<std::string>& restart_cmd,
                                       const std::function<void(int, const ChildProcess&)>& check) {
    std::mt19937 rng(7);
    std::uniform_int_distribution<int> dwell_ms(300, 1500);
    std::vector<double> gaps;
    HeadingFollower follower(path("echo.txt"));
    for (int i = 1; i <= rounds(); ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(dwell_ms(rng)));
      const double killed_at = wall_s();
      const auto t0 = Clock::now();
      victim->signal(SIGKILL);
      victim->wait_for(5s);
      victim = std::make_unique<ChildProcess>(restart_cmd, path(name + std::to_string(i) + ".txt"));
      follower.good_heading_after(killed_at);  // consume what arrived before
      follower.reset();
      if (!wait_good(follower, killed_at, 60s)) {
        ADD_FAILURE() << name << " round " << i << ": no good heading within 60 s of the restart\n"
                      << victim->output() << "\n--- fusion:\n"
                      << fusion_->output().substr(0, 3000);
        return gaps;
      }
      gaps.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
      if (check) check(i, *victim);
    }
    std::vector<double> sorted = gaps;
    std::sort(sorted.begin(), sorted.end());
    std::printf(
        "[ figures ] %s killed and restarted %zu times: heading gap p50 %.2f s, max %.2f s\n",
        name.c_str(), gaps.size(), sorted[sorted.size() / 2], sorted.back());
    return gaps;
  }

  std::unique_ptr<ChildProcess> echo_, calibrator_, fusion_, reader_;
};

TEST_F(Faults, AKilledCalibratorResumesItsCalibrationEveryTime) {
  start_pipeline();
  if (HasFatalFailure()) return;
  const auto gaps =
      kill_and_restart(calibrator_, "cal", calibrator_cmd(), [](int i, const ChildProcess& c) {
        // The restarted calibrator has the calibration back from its state file (never lost to a
        // kill during a save): it says so before any new fit.
        const auto deadline = Clock::now() + 10s;
        while (Clock::now() < deadline &&
               c.output().find("resumed calibration #") == std::string::npos) {
          std::this_thread::sleep_for(20ms);
        }
        EXPECT_NE(c.output().find("resumed calibration #"), std::string::npos)
            << "round " << i << ":\n"
            << c.output();
        EXPECT_EQ(c.output().find("starting with no calibration"), std::string::npos) << c.output();
      });
  EXPECT_EQ(static_cast<int>(gaps.size()), rounds());
}

TEST_F(Faults, HeadingsResumeAfterTheFusionIsKilled) {
  start_pipeline();
  if (HasFatalFailure()) return;
  const auto gaps = kill_and_restart(fusion_, "fusion", fusion_cmd(), {});
  EXPECT_EQ(static_cast<int>(gaps.size()), rounds());
}

TEST_F(Faults, HeadingsResumeAfterTheReaderIsKilled) {
  start_pipeline();
  if (HasFatalFailure()) return;
  const auto gaps = kill_and_restart(reader_, "reader", reader_cmd(), {});
  EXPECT_EQ(static_cast<int>(gaps.size()), rounds());
}

}  // namespace
