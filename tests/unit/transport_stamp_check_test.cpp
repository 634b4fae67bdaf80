// Time rules 1, 3 and 4 for live CAN frames (FrameStampCheck), without a bus: frames are made by
// hand with the stamps a stepped host clock would give them.
#include <gtest/gtest.h>

#include <limits>

#include "ecompass/transport/frame_stamp_check.hpp"

using namespace ecompass::transport;

namespace {
constexpr std::int64_t kSecond = 1'000'000'000;
constexpr std::int64_t kNow = 1'765'000'000 * kSecond;  // December 2025

CanFrame frame(std::uint32_t id, std::int64_t stamp_ns, bool extended = false) {
  CanFrame f;
  f.id = id;
  f.extended = extended;
  f.len = 8;
  f.stamp_ns = stamp_ns;
  return f;
}
}  // namespace

TEST(FrameStampCheck, IncreasingStampsPerIdAreAccepted) {
  FrameStampCheck check;
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(check.check(frame(0x100, kNow + i * 1000), kNow), StampVerdict::kAccepted);
    EXPECT_EQ(check.check(frame(0x101, kNow + i * 1000), kNow), StampVerdict::kAccepted);
  }
  EXPECT_EQ(check.rejections().total(), 0u);
  EXPECT_EQ(check.streams(), 2u);
}

TEST(FrameStampCheck, RepeatedOrEarlierStampOfTheSameIdIsDroppedAndCounted) {
  FrameStampCheck check;
  ASSERT_EQ(check.check(frame(0x100, kNow), kNow), StampVerdict::kAccepted);
  bool first = false;
  EXPECT_EQ(check.check(frame(0x100, kNow), kNow, &first), StampVerdict::kNotIncreasing);
  EXPECT_TRUE(first);
  // A clock stepped back one second: every frame before the old newest stamp is dropped...
  EXPECT_EQ(check.check(frame(0x100, kNow - kSecond), kNow, &first), StampVerdict::kNotIncreasing);
  EXPECT_FALSE(first);
  // ...and the stream resumes once its stamps pass the newest accepted one.
  EXPECT_EQ(check.check(frame(0x100, kNow + 1), kNow), StampVerdict::kAccepted);
  EXPECT_EQ(check.rejections().time_not_increasing, 2u);
  EXPECT_EQ(check.rejections().total(), 2u);
}

TEST(FrameStampCheck, StreamsAreKeyedByIdAndFormat) {
  FrameStampCheck check;
  ASSERT_EQ(check.check(frame(0x100, kNow), kNow), StampVerdict::kAccepted);
  // Another id, and the same number as a 29-bit id, are streams of their own.
  EXPECT_EQ(check.check(frame(0x101, kNow), kNow), StampVerdict::kAccepted);
  EXPECT_EQ(check.check(frame(0x100, kNow, true), kNow), StampVerdict::kAccepted);
  EXPECT_EQ(check.streams(), 3u);
}

TEST(FrameStampCheck, StampMoreThanSixtySecondsAheadIsDroppedAndDoesNotPoisonTheStream) {
  FrameStampCheck check;
  EXPECT_EQ(check.check(frame(0x100, kNow + 60 * kSecond), kNow), StampVerdict::kAccepted);
  bool first = false;
  EXPECT_EQ(check.check(frame(0x100, kNow + 60 * kSecond + 1), kNow, &first),
            StampVerdict::kInFuture);
  EXPECT_TRUE(first);
  // A year ahead (a clock jump) on a fresh id: dropped, so it does not become the id's newest.
  EXPECT_EQ(check.check(frame(0x200, kNow + 365 * 86400 * kSecond), kNow), StampVerdict::kInFuture);
  EXPECT_EQ(check.check(frame(0x200, kNow), kNow), StampVerdict::kAccepted);
  EXPECT_EQ(check.rejections().time_in_future, 2u);
}

TEST(FrameStampCheck, StampOutsideTheRangeIsDroppedWhateverTheClock) {
  FrameStampCheck check;
  bool first = false;
  EXPECT_EQ(check.check(frame(0x100, -1), kNow, &first), StampVerdict::kOutOfRange);
  EXPECT_TRUE(first);
  EXPECT_EQ(check.check(frame(0x100, kLatestStampNs + 1), kLatestStampNs, &first),
            StampVerdict::kOutOfRange);
  EXPECT_FALSE(first);
  // Extreme clocks: no overflow, a valid stamp judged against them.
  const auto min = std::numeric_limits<std::int64_t>::min();
  const auto max = std::numeric_limits<std::int64_t>::max();
  EXPECT_EQ(check.check(frame(0x100, kLatestStampNs), min), StampVerdict::kInFuture);
  EXPECT_EQ(check.check(frame(0x100, kLatestStampNs), max), StampVerdict::kAccepted);
  EXPECT_EQ(check.rejections().time_out_of_range, 2u);
  EXPECT_EQ(check.streams(), 1u);
}

TEST(FrameStampCheck, NewIdsBeyondTheBoundAreRefusedAndCounted) {
  FrameStampCheckParams params;
  params.max_streams = 2;
  FrameStampCheck check(params);
  EXPECT_EQ(check.check(frame(1, kNow), kNow), StampVerdict::kAccepted);
  EXPECT_EQ(check.check(frame(2, kNow), kNow), StampVerdict::kAccepted);
  EXPECT_EQ(check.check(frame(3, kNow), kNow), StampVerdict::kStreamsRefused);
  EXPECT_EQ(check.check(frame(1, kNow + 1), kNow), StampVerdict::kAccepted);  // known ids go on
  EXPECT_EQ(check.rejections().streams_refused, 1u);
  check.reset_streams();
  EXPECT_EQ(check.check(frame(3, kNow), kNow), StampVerdict::kAccepted);
  EXPECT_EQ(check.rejections().streams_refused, 1u);  // counters kept
}

TEST(FrameStampCheck, VerdictNamesAreTheStatusCounters) {
  EXPECT_STREQ(to_string(StampVerdict::kOutOfRange), "time_out_of_range");
  EXPECT_STREQ(to_string(StampVerdict::kNotIncreasing), "time_not_increasing");
  EXPECT_STREQ(to_string(StampVerdict::kInFuture), "time_in_future");
  EXPECT_STREQ(to_string(StampVerdict::kStreamsRefused), "streams_refused");
}
