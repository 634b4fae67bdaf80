// candump filter syntax -> kernel filters (pure parser) and the kernel's matching rule.
#include <gtest/gtest.h>

#include "ecompass/transport/can_filter.hpp"

using namespace ecompass::transport;

namespace {
constexpr std::uint32_t kEff = 0x80000000u;
constexpr std::uint32_t kInv = 0x20000000u;
}  // namespace

TEST(CanFilterParse, EmptyAcceptsEveryDataFrameAndNoErrors) {
  auto r = parse_can_filters("");
  ASSERT_TRUE(r) << r.error();
  EXPECT_TRUE(r->filters.empty());
  EXPECT_EQ(r->error_mask, 0u);
  EXPECT_TRUE(r->accepts(0x123));
  EXPECT_TRUE(r->accepts(0x1234567 | kEff));
}

TEST(CanFilterParse, IdMaskAndInverseAndLists) {
  auto r = parse_can_filters("123:7FF,200~700,1A0:7F0");
  ASSERT_TRUE(r) << r.error();
  const auto& f = r->filters;
  ASSERT_EQ(f.size(), 3u);
  EXPECT_EQ(f[0].can_id, 0x123u);
  EXPECT_EQ(f[0].can_mask, 0x7FFu);
  EXPECT_FALSE(f[0].inverted());
  EXPECT_EQ(f[1].can_id, 0x200u | kInv);
  EXPECT_EQ(f[1].can_mask, 0x700u);
  EXPECT_TRUE(f[1].inverted());
  // OR semantics: 0x123 by the first, 0x1A5 by the third, 0x300 by the inverse one.
  EXPECT_TRUE(r->accepts(0x123));
  EXPECT_TRUE(r->accepts(0x1A5));
  EXPECT_TRUE(r->accepts(0x300));
  EXPECT_FALSE(r->accepts(0x250));  // 0x2xx: inverse fails, others fail
}

TEST(CanFilterParse, EightDigitIdIsExtendedAsCandump) {
  auto r = parse_can_filters("12345678:1FFFFFFF,00000123:7FF");
  ASSERT_TRUE(r) << r.error();
  EXPECT_EQ(r->filters[0].can_id, 0x12345678u | kEff);
  EXPECT_EQ(r->filters[1].can_id, 0x123u | kEff);
  // The mask has no EFF bit, so the frame type is not compared: an SFF 0x123 matches too.
  EXPECT_TRUE(r->filters[1].matches(0x123));
  EXPECT_TRUE(r->filters[0].matches(0x12345678u | kEff));
  EXPECT_FALSE(r->filters[0].matches(0x12345679u | kEff));
  // With the EFF bit in the mask only extended frames match.
  auto strict = parse_can_filters("00000123:800007FF");
  ASSERT_TRUE(strict);
  EXPECT_TRUE(strict->accepts(0x123 | kEff));
  EXPECT_FALSE(strict->accepts(0x123));
  // An SFF filter whose mask asks for EFF == 0 rejects extended frames.
  auto sff_only = parse_can_filters("123:C00007FF");
  ASSERT_TRUE(sff_only);
  EXPECT_TRUE(sff_only->accepts(0x123));
  EXPECT_FALSE(sff_only->accepts(0x123 | kEff));
}

TEST(CanFilterParse, ErrorMaskAndJoin) {
  auto r = parse_can_filters("#000000FF,j,100:700,1F0~7F0");
  ASSERT_TRUE(r) << r.error();
  EXPECT_EQ(r->error_mask, 0xFFu);
  EXPECT_TRUE(r->join);
  EXPECT_TRUE(r->accepts(0x1A0));   // both match
  EXPECT_FALSE(r->accepts(0x1F3));  // second fails
  EXPECT_FALSE(r->accepts(0x200));  // first fails
  // The error flag never enters a data mask (candump clears it).
  auto e = parse_can_filters("123:3FFFFFFF");
  ASSERT_TRUE(e);
  EXPECT_EQ(e->filters[0].can_mask, 0x1FFFFFFFu);
}

TEST(CanFilterParse, MalformedFiltersNameTheItem) {
  for (const char* bad : {"123", "12x:7FF", "123:", ":7FF", "123:7FF,", "123:7FF,,200:700", "#",
                          "#xyz", "123456789:1", "k"}) {
    auto r = parse_can_filters(bad);
    EXPECT_FALSE(r) << bad;
    EXPECT_NE(r.error().find("filter "), std::string::npos) << bad << ": " << r.error();
  }
  auto r = parse_can_filters("123:7FF,12G:7FF");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("filter 2 ('12G:7FF')"), std::string::npos) << r.error();
}

TEST(CanFilterParse, FormatRoundTrips) {
  for (const char* text :
       {"123:7FF", "200~700,1A0:7F0", "12345678:1FFFFFFF,#000000FF", "100:700,1F0~7F0,j"}) {
    auto a = parse_can_filters(text);
    ASSERT_TRUE(a) << text;
    auto b = parse_can_filters(format_can_filters(*a));
    ASSERT_TRUE(b) << format_can_filters(*a) << ": " << b.error();
    ASSERT_EQ(a->filters.size(), b->filters.size());
    for (std::size_t i = 0; i < a->filters.size(); ++i) {
      EXPECT_EQ(a->filters[i].can_id, b->filters[i].can_id) << text;
      EXPECT_EQ(a->filters[i].can_mask, b->filters[i].can_mask) << text;
    }
    EXPECT_EQ(a->error_mask, b->error_mask);
    EXPECT_EQ(a->join, b->join);
  }
}
