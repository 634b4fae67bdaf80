// sim::Pacer, the wall-clock pacing of `sim --can` and `reader --candump --pace`: deadlines are
// absolute offsets from the first stamp divided by the speed, and a deadline past what the
// steady clock can count saturates instead of overflowing.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>

#include "ecompass/sim/pacer.hpp"

namespace ecompass::sim {
namespace {

using Clock = std::chrono::steady_clock;
constexpr std::int64_t kS = 1'000'000'000;

TEST(Pacer, DeadlinesAreOffsetsFromTheFirstStampOverTheSpeed) {
  Pacer pacer(2.0);
  const auto first = pacer.due(1'700'000'000 * kS);
  EXPECT_LE(first, Clock::now());  // the first frame is due at once
  EXPECT_EQ(pacer.due(1'700'000'010 * kS) - first, std::chrono::seconds(5));
  EXPECT_EQ(pacer.due(1'699'999'990 * kS) - first, std::chrono::seconds(-5));  // late: at once
}

TEST(Pacer, WaitingTakesTheRecordedTimeAtLeast) {
  Pacer pacer;
  const auto t0 = Clock::now();
  pacer.wait_until_due(0);
  const auto late = pacer.wait_until_due(80'000'000);           // 80 ms later in the log
  EXPECT_GE(Clock::now() - t0, std::chrono::milliseconds(80));  // only a lower bound
  EXPECT_GE(late.count(), 0);
}

TEST(Pacer, ADeadlinePastTheClocksRangeSaturates) {
  // A 100-year gap at speed 0.01 is 10,000 years: past int64 nanoseconds (292 years). The
  // unchecked conversion was undefined behaviour and made the frame due at once.
  Pacer pacer(0.01);
  pacer.due(0);
  EXPECT_EQ(pacer.due(kS * 86'400 * 365 * 100), Clock::time_point::max());
  // Just inside the range it is an ordinary deadline.
  Pacer slow(0.5);
  const auto first = slow.due(0);
  EXPECT_EQ(slow.due(kS * 86'400 * 365 * 100) - first,
            std::chrono::seconds(int64_t{200} * 365 * 86'400));
}

}  // namespace
}  // namespace ecompass::sim
