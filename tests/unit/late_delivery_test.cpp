// LateDelivery: a backlog after a stall is late, a clock offset or drift between hosts is not,
// and a step of the writer's clock is taken as the new baseline once it has lasted.
#include "ecompass/component/late_delivery.hpp"

#include <gtest/gtest.h>

#include <cstdint>

namespace {

using ecompass::component::LateDelivery;
constexpr std::int64_t kMs = 1'000'000;
constexpr std::int64_t kS = 1'000'000'000;

TEST(LateDelivery, AnOffsetBetweenTheHostsClocksIsNotLateness) {
  LateDelivery d;
  // The writer's clock 40 s ahead: every delay is -40 s, none late.
  for (std::int64_t t = 0; t < 60 * kS; t += 5 * kMs)
    EXPECT_FALSE(d.late(t + 40 * kS, t + kMs)) << t;
}

TEST(LateDelivery, ABacklogAfterAStallIsLateAndTheFreshSamplesAreNot) {
  LateDelivery d;
  std::int64_t t = 0;
  for (; t < 10 * kS; t += 5 * kMs) ASSERT_FALSE(d.late(t, t + kMs));
  // Stopped for 6 s: the samples written meanwhile are received together at the resume, then
  // the fresh ones as before.
  const std::int64_t resume = t + 6 * kS;
  int late = 0;
  for (; t < resume; t += 5 * kMs) late += d.late(t, resume + (t % kMs)) ? 1 : 0;
  // Written more than 1 s before the resume (the baseline rose 6 ms over the stall): 5 s of 5 ms
  // samples.
  EXPECT_NEAR(late, 1000, 2);
  for (; t < resume + 5 * kS; t += 5 * kMs) EXPECT_FALSE(d.late(t, t + kMs)) << t;
}

TEST(LateDelivery, AStepOfTheWritersClockBecomesTheBaseline) {
  LateDelivery d;
  std::int64_t t = 0;
  for (; t < 5 * kS; t += 10 * kMs) ASSERT_FALSE(d.late(t, t + kMs));
  // The writer's clock steps back by 10 s: every delay is 10 s longer, for good. Late for the
  // first 3 s (it looks like a backlog), then the new baseline.
  int late = 0;
  for (std::int64_t end = t + 10 * kS; t < end; t += 10 * kMs)
    late += d.late(t - 10 * kS, t + kMs) ? 1 : 0;
  EXPECT_EQ(late, 300);
  EXPECT_FALSE(d.late(t - 10 * kS, t + kMs));
}

TEST(LateDelivery, ASlowDriftIsFollowed) {
  LateDelivery d;
  // The delay grows by 100 ppm (0.1 ms per s) for an hour: 0.36 s in all, never late, and the
  // baseline rises with it (a stall's 2.5 s backlog is still late at the end).
  std::int64_t t = 0;
  for (; t < 3600 * kS; t += 100 * kMs) ASSERT_FALSE(d.late(t, t + kMs + t / 10000)) << t;
  EXPECT_TRUE(d.late(t - 2500 * kMs, t + kMs + t / 10000));
}

}  // namespace
