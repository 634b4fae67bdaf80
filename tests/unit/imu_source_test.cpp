// ImuSourceSelector: each instant taken once from a reader that writes both the separate and the
// combined IMU topics, the separate ones taken again when the combined one falls silent, and
// only accepted samples moving the choice.
#include "ecompass/component/imu_source.hpp"

#include <gtest/gtest.h>

#include <limits>

using ecompass::component::ImuSourceSelector;
using Via = ImuSourceSelector::Via;
using Part = ImuSourceSelector::Part;

namespace {
// As a component does with a core that accepts everything it is given.
bool give(ImuSourceSelector& sel, Via via, Part part, std::int64_t t) {
  if (!sel.wanted(via, part, t)) return false;
  sel.accepted(via, part, t);
  return true;
}
}  // namespace

TEST(ImuSourceSelector, SeparateOnlyTakesEverything) {
  ImuSourceSelector sel;
  for (std::int64_t t = 1; t <= 5; ++t) {
    EXPECT_TRUE(give(sel, Via::kSeparate, Part::kAccel, t));
    EXPECT_TRUE(give(sel, Via::kSeparate, Part::kGyro, t));
  }
  EXPECT_EQ(sel.duplicates(), 0u);
  EXPECT_FALSE(sel.combined(Part::kAccel));
}

TEST(ImuSourceSelector, BothTopicsGiveEachInstantOnce) {
  ImuSourceSelector sel;
  // The separate topic delivers t=1,2 before the combined one is heard from (matched later).
  EXPECT_TRUE(give(sel, Via::kSeparate, Part::kAccel, 1));
  EXPECT_TRUE(give(sel, Via::kSeparate, Part::kAccel, 2));
  EXPECT_FALSE(give(sel, Via::kCombined, Part::kAccel, 1));
  EXPECT_FALSE(give(sel, Via::kCombined, Part::kAccel, 2));
  EXPECT_TRUE(give(sel, Via::kCombined, Part::kAccel, 3));
  EXPECT_FALSE(give(sel, Via::kSeparate, Part::kAccel, 3));
  EXPECT_FALSE(give(sel, Via::kSeparate, Part::kAccel, 4));  // separate first this time
  EXPECT_TRUE(give(sel, Via::kCombined, Part::kAccel, 4));
  EXPECT_EQ(sel.duplicates(), 4u);
  EXPECT_TRUE(sel.combined(Part::kAccel));
  // The gyroscope's choice is its own: none of it came combined yet.
  EXPECT_FALSE(sel.combined(Part::kGyro));
  EXPECT_TRUE(give(sel, Via::kSeparate, Part::kGyro, 4));
}

TEST(ImuSourceSelector, FallsBackWhenTheCombinedTopicIsSilent) {
  ImuSourceSelector sel(100);
  EXPECT_TRUE(give(sel, Via::kCombined, Part::kGyro, 1000));
  EXPECT_FALSE(give(sel, Via::kSeparate, Part::kGyro, 1100));  // within 100 ns of it: a copy
  EXPECT_TRUE(give(sel, Via::kSeparate, Part::kGyro, 1101));   // silent for longer: separate again
  EXPECT_FALSE(sel.combined(Part::kGyro));
  EXPECT_TRUE(give(sel, Via::kSeparate, Part::kGyro, 1200));
}

// A combined sample the core refuses (here: stamped in 2036, refused as in the future) is no
// evidence that the topic carries the sensor: the separate topic stays the source.
TEST(ImuSourceSelector, ARefusedCombinedSampleDoesNotMoveTheChoice) {
  ImuSourceSelector sel;
  const std::int64_t now = 1'700'000'000'000'000'000, future = 2'100'000'000'000'000'000;
  EXPECT_TRUE(give(sel, Via::kSeparate, Part::kAccel, now));
  EXPECT_TRUE(sel.wanted(Via::kCombined, Part::kAccel, future));  // the core decides ...
  // ... and refuses it: accepted() is not called.
  EXPECT_FALSE(sel.combined(Part::kAccel));
  for (int k = 1; k <= 100; ++k)
    EXPECT_TRUE(give(sel, Via::kSeparate, Part::kAccel, now + k * 5'000'000));
  EXPECT_EQ(sel.duplicates(), 0u);
}

TEST(ImuSourceSelector, ExtremeStampsDoNotOverflow) {
  ImuSourceSelector sel(100);
  const auto lo = std::numeric_limits<std::int64_t>::min();
  const auto hi = std::numeric_limits<std::int64_t>::max();
  EXPECT_TRUE(give(sel, Via::kCombined, Part::kAccel, lo + 1));
  EXPECT_TRUE(give(sel, Via::kSeparate, Part::kAccel, hi));  // far later: falls back
  EXPECT_FALSE(sel.combined(Part::kAccel));
}
