// ExitWatchdog (components/dds): a step that overruns its grace ends the process with the status
// given, saying what hung; a step that finishes in time leaves the process alone.
#include "ecompass/dds/exit_watchdog.hpp"

#include <gtest/gtest.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <thread>

using ecompass::dds::ExitWatchdog;
using namespace std::chrono_literals;

TEST(ExitWatchdogDeathTest, AStepThatHangsEndsTheProcessWithTheStatusGiven) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(
      {
        spdlog::set_default_logger(spdlog::stderr_color_mt("test"));  // gtest reads the stderr
        const ExitWatchdog w(100ms, 7, "deleting the test participant");
        std::this_thread::sleep_for(10s);  // the hang
      },
      ::testing::ExitedWithCode(7), "deleting the test participant did not finish within 100 ms");
}

TEST(ExitWatchdog, AStepThatFinishesInTimeLeavesTheProcessRunning) {
  const auto t0 = std::chrono::steady_clock::now();
  {
    const ExitWatchdog w(2000ms, 7, "a quick step");
    std::this_thread::sleep_for(10ms);
  }
  // Destroying it stops the watch at once (it does not wait out the grace).
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 1s);
  std::this_thread::sleep_for(50ms);
  SUCCEED() << "still running";
}
