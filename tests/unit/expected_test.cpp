// Expected<T>: a value or the message of why there is none (common/include/ecompass/expected.hpp).
#include "ecompass/expected.hpp"

#include <gtest/gtest.h>

#include <memory>
#include <string>

namespace {
using ecompass::Expected;
using ecompass::Unexpected;

Expected<int> parse_digit(char c) {
  if (c < '0' || c > '9') return Unexpected(std::string("not a digit: '") + c + "'");
  return c - '0';
}

TEST(Expected, HoldsTheValueOrTheMessage) {
  const auto seven = parse_digit('7');
  ASSERT_TRUE(seven);
  EXPECT_EQ(*seven, 7);
  EXPECT_EQ(seven.error(), "");
  const auto x = parse_digit('x');
  ASSERT_FALSE(x);
  EXPECT_EQ(x.error(), "not a digit: 'x'");
  EXPECT_EQ(x.value_or(-1), -1);
}

TEST(Expected, ReadingTheValueOfAFailureThrowsWithItsMessage) {
  const auto x = parse_digit('x');
  try {
    (void)x.value();
    FAIL() << "value() of a failure returned";
  } catch (const ecompass::BadExpectedAccess& e) {
    EXPECT_NE(std::string(e.what()).find("not a digit: 'x'"), std::string::npos) << e.what();
  }
}

TEST(Expected, MovesMoveOnlyValuesOut) {
  Expected<std::unique_ptr<int>> p = std::make_unique<int>(3);
  ASSERT_TRUE(p);
  EXPECT_EQ(**p, 3);
  std::unique_ptr<int> taken = *std::move(p);
  EXPECT_EQ(*taken, 3);
}

TEST(Expected, VoidIsSuccessOrTheMessage) {
  const Expected<void> ok;
  EXPECT_TRUE(ok);
  EXPECT_NO_THROW(ok.value());
  const Expected<void> failed = Unexpected("disk full");
  ASSERT_FALSE(failed);
  EXPECT_EQ(failed.error(), "disk full");
  EXPECT_THROW(failed.value(), ecompass::BadExpectedAccess);
}

}  // namespace
