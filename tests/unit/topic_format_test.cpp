// `ecompass echo --csv` rows: a text field holding a comma, a quote or a line break is quoted
// (RFC 4180), so that any DDS writer's sensor_id (the ids are input: another application may
// write "a,b") cannot shift the later columns.
#include "topic_format.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

using ecompass::ComponentStatus;
using ecompass::MagSample;
using ecompass::tools::TopicFormat;

namespace {

// The row's fields, read back as a CSV reader would (quoted fields, doubled quotes).
std::vector<std::string> fields(const std::string& row) {
  std::vector<std::string> out(1);
  bool quoted = false;
  for (std::size_t i = 0; i < row.size(); ++i) {
    const char c = row[i];
    if (quoted && c == '"' && i + 1 < row.size() && row[i + 1] == '"') {
      out.back() += '"';
      ++i;
    } else if (c == '"') {
      quoted = !quoted;
    } else if (c == ',' && !quoted) {
      out.emplace_back();
    } else {
      out.back() += c;
    }
  }
  return out;
}

}  // namespace

TEST(TopicFormat, ATextFieldWithACommaOrQuoteStaysOneColumn) {
  for (const std::string id : {"imu0", "a,b", "say \"hi\"", "x\ny"}) {
    MagSample s;
    s.sensor_id(id);
    s.seq(7);
    const auto header = fields(TopicFormat<MagSample>::header());
    const auto row = fields(TopicFormat<MagSample>::csv(s));
    ASSERT_EQ(row.size(), header.size()) << TopicFormat<MagSample>::csv(s);
    EXPECT_EQ(row[0], id);
    EXPECT_EQ(row[2], "7");
  }
  ComponentStatus st;
  st.component_id("calibrator,1");
  st.sensor_id("a\"b");
  st.detail("fit \"good\", 3 sensors");
  const auto header = fields(TopicFormat<ComponentStatus>::header());
  const auto row = fields(TopicFormat<ComponentStatus>::csv(st));
  ASSERT_EQ(row.size(), header.size()) << TopicFormat<ComponentStatus>::csv(st);
  EXPECT_EQ(row[0], "calibrator,1");
  EXPECT_EQ(row[2], "a\"b");
  EXPECT_EQ(row[6], "fit \"good\", 3 sensors");
}
