// ImuSourceSelector: each instant taken once from a reader that writes both the separate and the
// combined IMU topics, and the separate ones taken again when the combined one falls silent.
#include "ecompass/component/imu_source.hpp"

#include <gtest/gtest.h>

#include <limits>

using ecompass::component::ImuSourceSelector;
using Via = ImuSourceSelector::Via;
using Part = ImuSourceSelector::Part;

TEST(ImuSourceSelector, SeparateOnlyTakesEverything) {
  ImuSourceSelector sel;
  for (std::int64_t t = 1; t <= 5; ++t) {
    EXPECT_TRUE(sel.take(Via::kSeparate, Part::kAccel, t));
    EXPECT_TRUE(sel.take(Via::kSeparate, Part::kGyro, t));
  }
  EXPECT_EQ(sel.duplicates(), 0u);
  EXPECT_FALSE(sel.combined(Part::kAccel));
}

TEST(ImuSourceSelector, BothTopicsGiveEachInstantOnce) {
  ImuSourceSelector sel;
  // The separate topics deliver t=1,2 before the combined one is heard from (matched later).
  EXPECT_TRUE(sel.take(Via::kSeparate, Part::kAccel, 1));
  EXPECT_TRUE(sel.take(Via::kSeparate, Part::kAccel, 2));
  EXPECT_FALSE(sel.take(Via::kCombined, Part::kAccel, 1));
  EXPECT_FALSE(sel.take(Via::kCombined, Part::kAccel, 2));
  EXPECT_TRUE(sel.take(Via::kCombined, Part::kAccel, 3));
  EXPECT_FALSE(sel.take(Via::kSeparate, Part::kAccel, 3));
  EXPECT_TRUE(sel.take(Via::kCombined, Part::kAccel, 4));
  EXPECT_FALSE(sel.take(Via::kSeparate, Part::kAccel, 4));
  EXPECT_EQ(sel.duplicates(), 4u);
  EXPECT_TRUE(sel.combined(Part::kAccel));
  // The gyroscope's choice is its own: none of it came combined yet.
  EXPECT_FALSE(sel.combined(Part::kGyro));
  EXPECT_TRUE(sel.take(Via::kSeparate, Part::kGyro, 4));
}

TEST(ImuSourceSelector, FallsBackWhenTheCombinedTopicIsSilent) {
  ImuSourceSelector sel(100);
  EXPECT_TRUE(sel.take(Via::kCombined, Part::kGyro, 1000));
  EXPECT_FALSE(sel.take(Via::kSeparate, Part::kGyro, 1100));  // within 100 ns of it: a copy
  EXPECT_TRUE(sel.take(Via::kSeparate, Part::kGyro, 1101));   // silent for longer: separate again
  EXPECT_FALSE(sel.combined(Part::kGyro));
  EXPECT_TRUE(sel.take(Via::kSeparate, Part::kGyro, 1200));
}

TEST(ImuSourceSelector, ExtremeStampsDoNotOverflow) {
  ImuSourceSelector sel(100);
  const auto lo = std::numeric_limits<std::int64_t>::min();
  const auto hi = std::numeric_limits<std::int64_t>::max();
  EXPECT_TRUE(sel.take(Via::kCombined, Part::kAccel, lo + 1));
  EXPECT_TRUE(sel.take(Via::kSeparate, Part::kAccel, hi));  // far later: falls back
  EXPECT_FALSE(sel.combined(Part::kAccel));
}
