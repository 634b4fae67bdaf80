// Two processes exchange ecompass::Heading over Fast DDS with the project's heading QoS
// (RELIABLE, TRANSIENT_LOCAL depth 1): live delivery without loss, and a late joiner that gets
// the last sample at once.
#include <gtest/gtest.h>

#include <chrono>
#include <sstream>
#include <string>
#include <thread>

#include "process.hpp"

namespace {
using ecompass::test::bin;
using ecompass::test::ChildProcess;
using namespace std::chrono_literals;

std::vector<unsigned long long> seqs(const std::string& out) {
  std::vector<unsigned long long> v;
  std::istringstream in(out);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("seq=", 0) == 0) v.push_back(std::stoull(line.substr(4)));
  }
  return v;
}

bool wait_for_line(const ChildProcess& p, const std::string& text, std::chrono::seconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    if (p.output().find(text) != std::string::npos) return true;
    std::this_thread::sleep_for(20ms);
  }
  return false;
}

class HeadingPubSub : public ecompass::test::DdsTest {
 protected:
  std::string dir_ = ecompass::test::make_temp_dir("heading_pubsub_");
};

TEST_F(HeadingPubSub, ReliableDeliveryOfEverySampleInOrder) {
  ChildProcess sub({bin("heading_probe"), "subscribe", "front", "99", "30000"}, dir_ + "/sub.txt");
  ASSERT_TRUE(wait_for_line(sub, "subscribed", 20s));
  ChildProcess pub({bin("heading_probe"), "publish", "100", "front", "1", "500"},
                   dir_ + "/pub.txt");
  auto sub_rc = sub.wait_for(40s);
  ASSERT_TRUE(sub_rc.has_value()) << sub.output();
  EXPECT_EQ(*sub_rc, 0) << sub.output();
  EXPECT_EQ(pub.wait_for(20s).value_or(-1), 0) << pub.output();
  auto got = seqs(sub.output());
  ASSERT_EQ(got.size(), 100u) << sub.output();
  for (unsigned long long i = 0; i < got.size(); ++i) EXPECT_EQ(got[i], i);
}

TEST_F(HeadingPubSub, LateJoinerReceivesTheLastSampleAtOnce) {
  ChildProcess pub({bin("heading_probe"), "publish", "50", "front", "0", "30000"},
                   dir_ + "/pub.txt");
  ASSERT_TRUE(wait_for_line(pub, "published 50", 20s)) << pub.output();
  std::this_thread::sleep_for(1s);  // the reader joins well after the last write
  ChildProcess sub({bin("heading_probe"), "subscribe", "front", "49", "15000"}, dir_ + "/sub.txt");
  auto sub_rc = sub.wait_for(30s);
  ASSERT_TRUE(sub_rc.has_value()) << sub.output();
  EXPECT_EQ(*sub_rc, 0) << sub.output();
  auto got = seqs(sub.output());
  // TRANSIENT_LOCAL with KEEP_LAST 1: exactly the newest sample, nothing older.
  ASSERT_EQ(got.size(), 1u) << sub.output();
  EXPECT_EQ(got[0], 49u);
  EXPECT_NE(sub.output().find("heading=7.500"), std::string::npos) << sub.output();  // 49*7.5 % 360
  pub.stop();
}

TEST_F(HeadingPubSub, OtherSensorIdsAreNotMixedIn) {
  ChildProcess pub({bin("heading_probe"), "publish", "10", "rear", "0", "20000"},
                   dir_ + "/pub.txt");
  ASSERT_TRUE(wait_for_line(pub, "published 10", 20s)) << pub.output();
  ChildProcess sub({bin("heading_probe"), "subscribe", "front", "9", "3000"}, dir_ + "/sub.txt");
  auto sub_rc = sub.wait_for(20s);
  ASSERT_TRUE(sub_rc.has_value());
  EXPECT_EQ(*sub_rc, 1) << "a subscriber for 'front' must time out on 'rear' data: "
                        << sub.output();
  EXPECT_TRUE(seqs(sub.output()).empty());
  pub.stop();
}

}  // namespace
