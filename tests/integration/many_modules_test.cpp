// Components serving several sensor modules, and what they do with samples any DDS application
// may write (DDS Security off): one calibrator and one fusion for two modules, each with its own
// state file, headings and calibration; a restricted fusion sees only its module; hostile samples
// (NaN, infinity, 1e308, stamps out of range, replayed or far in the future, unusable sensor
// ids) are refused and counted on ecompass/status while honest modules carry on.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <filesystem>
#include <limits>
#include <map>
#include <set>
#include <string>
#include <thread>

#include "ecompass.h"
#include "ecompass/dds/participant.hpp"
#include "ecompass/dds/subscription.hpp"
#include "ecompass/dds/time.hpp"
#include "process.hpp"

namespace {
using namespace std::chrono_literals;
using ecompass::test::ChildProcess;
using ecompass::test::count_occurrences;
namespace dds = ecompass::dds;

using ecompass::test::eventually;

// sensor_id -> producer of the last heading seen by `ecompass echo heading --csv`.
std::map<std::string, std::string> last_producers(const std::string& text) {
  std::map<std::string, std::string> out;
  for (const auto& row : ecompass::test::csv_rows(text, "sensor_id"))
    out[row.at("sensor_id")] = row.at("producer");
  return out;
}

class ManyModules : public ecompass::test::ProcessTest {};

TEST_F(ManyModules, OneCalibratorAndOneFusionServeTwoModulesEachWithItsOwnState) {
  ChildProcess calibrator(cmd({"calibrator", "--state", path("cal-{sensor}.json"), "--reset"}),
                          path("cal.txt"));
  ChildProcess fusion(cmd({"fusion"}), path("fusion.txt"));
  ChildProcess restricted(
      cmd({"fusion", "--sensor-id", "rear", "--id", "fusion-rear-only", "--strength", "1"}),
      path("rear_only.txt"));
  ChildProcess echo(cmd({"echo", "heading", "--csv", "--duration", "90"}), path("echo.txt"));
  std::this_thread::sleep_for(2s);
  ChildProcess r1(cmd({"reader", "--sensor-id", "front", "--sim", "tumble", "--sim-duration", "30",
                       "--speed", "4"}),
                  path("r1.txt"));
  ChildProcess r2(cmd({"reader", "--sensor-id", "rear", "--sim", "tumble", "--sim-duration", "30",
                       "--speed", "4", "--seed", "9"}),
                  path("r2.txt"));
  ASSERT_EQ(r1.wait_for(150s).value_or(-1), 0) << r1.output();
  ASSERT_EQ(r2.wait_for(150s).value_or(-1), 0) << r2.output();
  std::this_thread::sleep_for(2s);
  echo.stop();
  const auto producers = last_producers(echo.output());
  ASSERT_EQ(producers.count("front"), 1u) << fusion.output();
  ASSERT_EQ(producers.count("rear"), 1u) << fusion.output();
  // One fusion process for both (the restricted one has the lower strength: it does not own).
  EXPECT_EQ(producers.at("front"), producers.at("rear"));
  EXPECT_NE(producers.at("front").find("fusion-"), std::string::npos);
  EXPECT_NE(producers.at("rear"), "fusion-rear-only");
  // The restricted fusion made a core for its sensor only.
  EXPECT_NE(restricted.output().find("sensor 'rear': first sample"), std::string::npos)
      << restricted.output();
  EXPECT_EQ(restricted.output().find("sensor 'front': first sample"), std::string::npos)
      << restricted.output();
  EXPECT_EQ(calibrator.stop(), 0) << calibrator.output();
  // A state file per sensor, named by --state's {sensor}.
  EXPECT_TRUE(std::filesystem::exists(path("cal-front.json"))) << calibrator.output();
  EXPECT_TRUE(std::filesystem::exists(path("cal-rear.json"))) << calibrator.output();
  EXPECT_GE(count_occurrences(calibrator.output(), "front: calibration #"), 1u)
      << calibrator.output();
  EXPECT_GE(count_occurrences(calibrator.output(), "rear: calibration #"), 1u)
      << calibrator.output();
  // A restart resumes both at once, with no sample arriving.
  ChildProcess again(cmd({"calibrator", "--state", path("cal-{sensor}.json")}), path("cal2.txt"));
  EXPECT_TRUE(eventually(
      [&] { return count_occurrences(again.output(), "resumed calibration") == 2; }, 20s))
      << again.output();
}

// A participant of "another DDS application": writes whatever it likes on the raw topics.
class Intruder {
 public:
  Intruder() : p_(config()) {
    mag_ = &p_.create_writer(p_.topic<ecompass::MagSamplePubSubType>(dds::specs::kRawMag.name),
                             p_.writer_qos(dds::specs::kRawMag.writer_profile));
    accel_ =
        &p_.create_writer(p_.topic<ecompass::AccelSamplePubSubType>(dds::specs::kRawAccel.name),
                          p_.writer_qos(dds::specs::kRawAccel.writer_profile));
  }
  // The calibrator reads raw mag and accel, the fusion raw accel (and calibrated mag).
  bool matched() {
    eprosima::fastdds::dds::PublicationMatchedStatus a, b;
    mag_->get_publication_matched_status(a);
    accel_->get_publication_matched_status(b);
    return a.current_count >= 1 && b.current_count >= 2;
  }
  void write(const std::string& sensor, std::int64_t sec, std::uint32_t nanosec,
             Eigen::Vector3d v) {
    ecompass::MagSample m;
    m.sensor_id(sensor);
    ecompass::Stamp s;
    s.sec(static_cast<std::int32_t>(sec));
    s.nanosec(nanosec);
    m.stamp(s);
    m.field_uT(dds::to_idl(v));
    mag_->write(&m);
    ecompass::AccelSample a;
    a.sensor_id(sensor);
    a.stamp(s);
    a.specific_force_mps2(dds::to_idl(v));
    accel_->write(&a);
  }
  dds::Participant& participant() { return p_; }

 private:
  static dds::ParticipantConfig config() {
    dds::ParticipantConfig c;
    c.name = "intruder";
    return dds::with_environment(c);
  }
  dds::Participant p_;
  eprosima::fastdds::dds::DataWriter *mag_, *accel_;
};

TEST_F(ManyModules, HostileSamplesAreRefusedAndCountedOnTheStatusTopic) {
  ChildProcess calibrator(cmd({"calibrator", "--state", path("s-{sensor}.json"), "--reset"}),
                          path("cal.txt"));
  ChildProcess fusion(cmd({"fusion"}), path("fusion.txt"));
  Intruder intruder;
  std::map<int, std::map<std::string, std::uint64_t>> counters;  // ComponentKind -> name -> value
  dds::Subscriptions subs;
  auto binding = subs.bind();
  subs.add(intruder.participant(), dds::specs::kStatus, [&](const ecompass::ComponentStatus& s) {
    for (const auto& c : s.counters()) counters[s.kind()][c.name().to_string()] = c.value();
  });
  ASSERT_TRUE(eventually([&] { return intruder.matched(); }, 20s))
      << "calibrator and fusion read the raw topics";
  const std::int64_t now = dds::wall_clock_ns() / 1'000'000'000;
  const double nan = std::nan(""), inf = std::numeric_limits<double>::infinity();
  const Eigen::Vector3d ok(20, 0, 45);
  intruder.write("evil", now, 0, {nan, 0, 0});
  intruder.write("evil", now, 0, {0, inf, 0});
  intruder.write("evil", now, 0, {0, 0, 1e308});
  intruder.write("evil", -5, 0, ok);                // 1969
  intruder.write("evil", now, 2'000'000'000u, ok);  // nanosec beyond a second
  intruder.write("evil", now + 3600, 0, ok);        // an hour ahead
  intruder.write("evil", now, 0, ok);               // honest
  intruder.write("evil", now - 1, 0, ok);           // replayed: earlier than the last
  intruder.write("../../etc/evil", now, 0, ok);     // no file name
  auto refused = [&](int kind) {
    std::lock_guard<std::mutex> lock(subs.mutex());
    auto& c = counters[kind];
    return c["non_finite"] >= 2 && c["value_out_of_range"] >= 1 && c["time_out_of_range"] >= 2 &&
           c["time_in_future"] >= 1 && c["time_not_increasing"] >= 1;
  };
  EXPECT_TRUE(eventually([&] { return refused(ecompass::COMPONENT_CALIBRATOR); }, 20s))
      << calibrator.output();
  EXPECT_TRUE(eventually([&] { return refused(ecompass::COMPONENT_FUSION); }, 20s))
      << fusion.output();
  {
    std::lock_guard<std::mutex> lock(subs.mutex());
    EXPECT_GE(counters[ecompass::COMPONENT_CALIBRATOR]["bad_sensor_id"], 1u);
  }
  EXPECT_NE(calibrator.output().find("refused (non_finite)"), std::string::npos)
      << calibrator.output();
  binding.unbind();
  // Still running, and stopping cleanly.
  EXPECT_EQ(fusion.stop(), 0) << fusion.output();
  EXPECT_EQ(calibrator.stop(), 0) << calibrator.output();
  EXPECT_FALSE(std::filesystem::exists(path("s-../../etc/evil.json")));
}

}  // namespace
