// The DDS pipeline, each component its own process (confined to a private network namespace
// by ctest): the full chain from a candump log matches the offline tools, zero loss at 1 kHz,
// late joiners, a restarted calibrator, stale input after the reader dies, two sensors kept
// apart, the combined IMU topic, and Cyclone DDS on both ends of the contract.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "ecompass.h"
#include "heading_log.hpp"
#include "host_network.hpp"
#include "process.hpp"

namespace {
using ecompass::test::bin;
using ecompass::test::ChildProcess;
using ecompass::test::read_text;
using namespace std::chrono_literals;

using ecompass::test::csv_rows;
using ecompass::test::eventually;

int run(const std::vector<std::string>& argv, const std::string& log) {
  ChildProcess p(argv, log);
  return p.wait_for(120s).value_or(-1);
}

double wrap180(double d) {
  d = std::fmod(d + 180.0, 360.0);
  if (d < 0) d += 360.0;
  return d - 180.0;
}

// Live headings (`echo --csv` output) against offline `fuse` rows of the same log, matched by
// time (the log's stamps start at 0, so a heading's stamp is the offline t_s), after 2 s.
struct HeadingDifference {
  double rms = std::numeric_limits<double>::quiet_NaN(), worst = 0;
  int compared = 0;
};
HeadingDifference live_vs_offline(const std::string& echo_csv,
                                  const std::vector<ecompass::test::CsvRow>& offline) {
  std::map<long long, double> live;
  for (const auto& r : csv_rows(echo_csv, "sensor_id"))
    live[std::llround(std::stod(r.at("stamp_s")) * 1e3)] = std::stod(r.at("magnetic_heading_deg"));
  HeadingDifference out;
  double sum_sq = 0;
  for (const auto& r : offline) {
    const long long ms = std::llround(std::stod(r.at("t_s")) * 1e3);
    if (ms < 2000) continue;  // start-up
    auto it = live.find(ms);
    if (it == live.end()) continue;
    const double d = wrap180(it->second - std::stod(r.at("heading_deg")));
    out.worst = std::max(out.worst, std::abs(d));
    sum_sq += d * d;
    ++out.compared;
  }
  if (out.compared > 0) out.rms = std::sqrt(sum_sq / out.compared);
  return out;
}

class Pipeline : public ecompass::test::ProcessTest {
 protected:
  // The offline tools on a log: `decode` (its command line without --output) -> in.csv,
  // calibrate -> cal.json, fuse -> off.csv: what the live chain must reproduce.
  void offline_chain(std::vector<std::string> decode) {
    decode.insert(decode.end(), {"--output", path("in.csv")});
    ASSERT_EQ(run(decode, path("dec.txt")), 0) << read_text(path("dec.txt"));
    ASSERT_EQ(run(cmd({"calibrate", "--input", path("in.csv"), "--output", path("cal.json")}),
                  path("cal.txt")),
              0)
        << read_text(path("cal.txt"));
    ASSERT_EQ(run(cmd({"fuse", "--input", path("in.csv"), "--calibration", path("cal.json"),
                       "--output", path("off.csv")}),
                  path("fuse.txt")),
              0)
        << read_text(path("fuse.txt"));
  }

  // The live chain of offline_chain's calibration, ready for a log: an echo of the headings, a
  // calibrator with cal.json and a fusion that has received it.
  struct LiveChain {
    std::unique_ptr<ChildProcess> echo, calibrator, fusion;
  };
  void start_live_chain(LiveChain& c) {
    c.echo = std::make_unique<ChildProcess>(
        cmd({"echo", "ecompass/heading", "--csv", "--duration", "60", "--sensor-id", "imu0"}),
        path("echo.txt"));
    c.calibrator = std::make_unique<ChildProcess>(
        cmd({"calibrator", "--calibration", path("cal.json"), "--state", path("st.json")}),
        path("calibrator.txt"));
    // A long alignment hold: on a loaded CI host the calibrator's hop can stall for more than
    // the default 0.5 s, and then fusion would (rightly, live) stop waiting for the
    // magnetometer; these tests are about equal numbers for equal input, so it waits.
    c.fusion = std::make_unique<ChildProcess>(
        cmd({"fusion", "--filter", "ekf", "--align-window", "10", "--stale-after", "10"}),
        path("fusion.txt"));
    // The calibration is input too (its field and dip are the disturbance detector's
    // reference, which offline `fuse --calibration` has from the first row): start the log
    // once fusion has it.
    ChildProcess& fusion = *c.fusion;
    ASSERT_TRUE(
        eventually([&] { return fusion.output().find("calibration #") != std::string::npos; }, 30s))
        << fusion.output();
  }
};

// A log stamped in 2039 is within the time rules' range (files go to 2100) but past what a DDS
// Stamp holds: the replay fails naming it, and writes no sample with a wrapped (1902) time.
TEST_F(Pipeline, ACandumpLogPast2038IsRefusedNotWrapped) {
  ASSERT_EQ(run(cmd({"sim", "--scenario", "static", "--duration", "1", "--start-time", "2200000000",
                     "--output", path("late.log")}),
                path("sim.txt")),
            0)
      << read_text(path("sim.txt"));
  ChildProcess echo(cmd({"echo", "raw/mag", "--csv", "--duration", "8"}), path("echo.txt"));
  ChildProcess reader(cmd({"reader", "--candump", path("late.log"), "--wait-subscribers", "3"}),
                      path("reader.txt"));
  EXPECT_EQ(reader.wait_for(60s).value_or(-1), 1) << reader.output();
  EXPECT_NE(reader.output().find("past 2038-01-19T03:14:07Z"), std::string::npos)
      << reader.output();
  EXPECT_NE(reader.output().find("replay failed"), std::string::npos) << reader.output();
  echo.wait_for(30s);
  EXPECT_EQ(echo.output().find("\nimu0,"), std::string::npos) << echo.output();
}

TEST_F(Pipeline, CandumpLogThroughTheChainMatchesOfflineFuse) {
  ASSERT_EQ(run(cmd({"sim", "--scenario", "tumble", "--duration", "20", "--seed", "3", "--output",
                     path("a.log"), "--truth", path("truth.csv")}),
                path("sim.txt")),
            0)
      << read_text(path("sim.txt"));
  ASSERT_NO_FATAL_FAILURE(offline_chain(cmd({"decode", "--input", path("a.log")})));

  LiveChain live;
  ASSERT_NO_FATAL_FAILURE(start_live_chain(live));
  ChildProcess& echo = *live.echo;
  ChildProcess& fusion = *live.fusion;
  // Paced at twice real time: ecompass/heading is KEEP_LAST 1 (a current value, not a log), so
  // a subscriber sees every heading only when they are not written in one burst.
  ChildProcess reader(cmd({"reader", "--candump", path("a.log"), "--pace", "--speed", "2"}),
                      path("reader.txt"));
  ASSERT_EQ(reader.wait_for(120s).value_or(-1), 0) << reader.output();
  const auto offline = csv_rows(read_text(path("off.csv")), "t_s");
  ASSERT_EQ(offline.size(), 4000u);
  ASSERT_TRUE(eventually([&] { return csv_rows(echo.output(), "sensor_id").size() >= 3900; }, 30s))
      << csv_rows(echo.output(), "sensor_id").size() << " headings\n"
      << fusion.output();
  fusion.stop();
  echo.stop();
  const auto diff = live_vs_offline(echo.output(), offline);
  ASSERT_GT(diff.compared, 2500) << "live and offline time steps do not line up";
  // Same filter, same samples in the same order: the same numbers up to CSV rounding.
  EXPECT_LT(diff.rms, 0.05) << "RMS live-offline difference";
  EXPECT_LT(diff.worst, 0.5);
}

// The counter `name=` of the newest status line of `component` (e.g. "fusion-") in `ecompass
// status` output, or -1.
long long status_counter(const std::string& status, const std::string& component,
                         const std::string& name) {
  long long value = -1;
  std::istringstream lines(status);
  for (std::string line; std::getline(lines, line);) {
    if (line.find(component) == std::string::npos) continue;
    const auto at = line.find(" " + name + "=");
    if (at != std::string::npos) value = std::stoll(line.substr(at + name.size() + 2));
  }
  return value;
}

// `reader --imu-topic both` on CAN FD frames: every instant's accelerometer and gyroscope travel
// as one ecompass/raw/imu sample and on the separate topics; the calibrator and the fusion take
// each instant once (none refused as a repeat), and the live headings are the offline ones.
TEST_F(Pipeline, CombinedImuTopicCarriesEachInstantOnceWithTheOfflineHeadings) {
  ASSERT_EQ(run(cmd({"sim", "--scenario", "tumble", "--fd", "--duration", "15", "--seed", "4",
                     "--output", path("fd.log")}),
                path("sim.txt")),
            0)
      << read_text(path("sim.txt"));
  const std::string can = std::string(ECOMPASS_SOURCE_DIR) + "/deploy/can/ecompass_module_fd";
  ASSERT_NO_FATAL_FAILURE(offline_chain(cmd(
      {"decode", "--input", path("fd.log"), "--dbc", can + ".dbc", "--mapping", can + ".yaml"})));

  ChildProcess imu(cmd({"echo", "ecompass/raw/imu", "--csv", "--duration", "60"}), path("imu.txt"));
  LiveChain live;
  ASSERT_NO_FATAL_FAILURE(start_live_chain(live));
  ChildProcess& echo = *live.echo;
  ChildProcess& fusion = *live.fusion;
  ChildProcess& calibrator = *live.calibrator;
  ChildProcess reader(cmd({"reader", "--candump", path("fd.log"), "--fd", "--imu-topic", "both",
                           "--pace", "--speed", "2"}),
                      path("reader.txt"));
  ASSERT_EQ(reader.wait_for(120s).value_or(-1), 0) << reader.output();
  const auto offline = csv_rows(read_text(path("off.csv")), "t_s");
  ASSERT_GT(offline.size(), 1400u);
  ASSERT_TRUE(eventually(
      [&] { return csv_rows(echo.output(), "sensor_id").size() >= offline.size() - 50; }, 30s))
      << csv_rows(echo.output(), "sensor_id").size() << " headings\n"
      << fusion.output();
  // A status report from each after the last sample (they report every second; ecompass status
  // prints the newest, durable, after listening).
  std::string st;
  ASSERT_TRUE(eventually(
      [&] {
        run(cmd({"status", "--wait", "3"}), path("status.txt"));
        st = read_text(path("status.txt"));
        const auto n = static_cast<long long>(offline.size());
        return status_counter(st, "fusion", "accel_in") >= n &&
               status_counter(st, "calibrator", "accel_in") >= n;
      },
      40s))
      << st;
  fusion.stop();
  calibrator.stop();
  echo.stop();
  imu.stop();

  // One ImuSample per FD frame (the last seq is the frames' count - 1), both parts present (no
  // SAMPLE_FLAG_ABSENT), seq without a gap from the first it received. (The echo may match the
  // reader's writer after the calibrator and the fusion did, which is all the reader waits for:
  // under ThreadSanitizer it missed the first 570 of 2800 samples.)
  const auto imu_rows = csv_rows(imu.output(), "sensor_id");
  ASSERT_GT(imu_rows.size(), offline.size() / 2);
  const auto first_seq = std::stoull(imu_rows.front().at("seq"));
  ASSERT_EQ(std::stoull(imu_rows.back().at("seq")), offline.size() - 1);
  for (std::size_t i = 0; i < imu_rows.size(); ++i) {
    ASSERT_EQ(std::stoull(imu_rows[i].at("seq")), first_seq + i);
    ASSERT_EQ(std::stoul(imu_rows[i].at("accel_flags")) & ecompass::SAMPLE_FLAG_ABSENT, 0u);
    ASSERT_EQ(std::stoul(imu_rows[i].at("gyro_flags")) & ecompass::SAMPLE_FLAG_ABSENT, 0u);
  }
  // Each instant taken once: the copies counted, none refused as not increasing in time.
  for (const char* component : {"fusion", "calibrator"}) {
    EXPECT_GT(status_counter(st, component, "imu_duplicates"), 0) << component << "\n" << st;
    EXPECT_EQ(status_counter(st, component, "time_not_increasing"), 0) << component << "\n" << st;
  }
  EXPECT_EQ(status_counter(st, "fusion", "accel_in"), static_cast<long long>(offline.size()));
  EXPECT_EQ(status_counter(st, "fusion", "gyro_in"), static_cast<long long>(offline.size()));

  const auto diff = live_vs_offline(echo.output(), offline);
  ASSERT_GT(diff.compared, 1000) << "live and offline time steps do not line up";
  EXPECT_LT(diff.rms, 0.05) << "RMS live-offline difference";
  EXPECT_LT(diff.worst, 0.5);
}

TEST_F(Pipeline, ZeroSampleLossAt1kHzPerSensor) {
  std::vector<std::unique_ptr<ChildProcess>> echos;
  for (const char* topic : {"ecompass/raw/mag", "ecompass/raw/accel", "ecompass/raw/gyro"}) {
    echos.push_back(
        std::make_unique<ChildProcess>(cmd({"echo", topic, "--csv", "--duration", "40"}),
                                       path(std::string(topic).substr(13) + ".txt")));
  }
  std::this_thread::sleep_for(3s);
  ChildProcess reader(cmd({"reader", "--sim", "static", "--sim-duration", "10", "--mag-rate",
                           "1000", "--accel-rate", "1000", "--gyro-rate", "1000"}),
                      path("reader.txt"));
  ASSERT_EQ(reader.wait_for(60s).value_or(-1), 0) << reader.output();
  for (auto& e : echos) {
    ASSERT_TRUE(eventually([&] { return csv_rows(e->output(), "sensor_id").size() >= 10000; }, 20s))
        << csv_rows(e->output(), "sensor_id").size();
    e->stop();
    const auto rows = csv_rows(e->output(), "sensor_id");
    std::set<unsigned long long> seqs;
    for (const auto& r : rows) seqs.insert(std::stoull(r.at("seq")));
    EXPECT_GE(rows.size(), 10000u);
    EXPECT_EQ(seqs.size(), rows.size()) << "duplicates";
    ASSERT_FALSE(seqs.empty());
    EXPECT_EQ(*seqs.begin(), 0u);
    EXPECT_EQ(*seqs.rbegin(), seqs.size() - 1) << "a gap: samples were lost";
  }
}

TEST_F(Pipeline, LateJoinersGetTheCalibrationAndHeadingAtOnceAndARestartedCalibratorResumes) {
  ChildProcess calibrator(cmd({"calibrator", "--state", path("state.json"), "--reset"}),
                          path("cal1.txt"));
  ChildProcess fusion(cmd({"fusion"}), path("fusion.txt"));
  std::this_thread::sleep_for(2s);
  ChildProcess reader(cmd({"reader", "--sim", "tumble", "--sim-duration", "40", "--speed", "4"}),
                      path("reader.txt"));
  ASSERT_EQ(reader.wait_for(60s).value_or(-1), 0) << reader.output();
  std::this_thread::sleep_for(1s);
  // A subscriber that joins after everything was written gets the newest calibration and heading.
  ChildProcess late_cal(
      cmd({"echo", "calibration/mag", "--csv", "--samples", "1", "--duration", "5"}),
      path("late_cal.txt"));
  ChildProcess late_heading(cmd({"echo", "heading", "--csv", "--samples", "1", "--duration", "5"}),
                            path("late_heading.txt"));
  ASSERT_EQ(late_cal.wait_for(20s).value_or(-1), 0);
  ASSERT_EQ(late_heading.wait_for(20s).value_or(-1), 0);
  const auto cal_rows = csv_rows(late_cal.output(), "sensor_id");
  ASSERT_EQ(cal_rows.size(), 1u) << late_cal.output() << calibrator.output();
  EXPECT_EQ(csv_rows(late_heading.output(), "sensor_id").size(), 1u) << late_heading.output();
  // The simulator's hard iron is (18, -9.5, 31) uT.
  EXPECT_NEAR(std::stod(cal_rows[0].at("hard_x")), 18.0, 1.0);
  EXPECT_NEAR(std::stod(cal_rows[0].at("hard_z")), 31.0, 1.0);

  // Stop (state flushed), restart with no reader running: the same calibration is back at once.
  EXPECT_EQ(calibrator.stop(), 0) << calibrator.output();
  ChildProcess restarted(cmd({"calibrator", "--state", path("state.json")}), path("cal2.txt"));
  ChildProcess again(
      cmd({"echo", "calibration/mag", "--csv", "--samples", "1", "--duration", "10"}),
      path("again.txt"));
  ASSERT_EQ(again.wait_for(20s).value_or(-1), 0);
  const auto resumed = csv_rows(again.output(), "sensor_id");
  ASSERT_EQ(resumed.size(), 1u) << restarted.output();
  EXPECT_EQ(resumed[0].at("hard_x"), cal_rows[0].at("hard_x"));
  EXPECT_EQ(resumed[0].at("seq"), cal_rows[0].at("seq"));
  EXPECT_NE(restarted.output().find("resumed calibration"), std::string::npos)
      << restarted.output();
}

TEST_F(Pipeline, CalibrationCommandsReachTheRunningCalibrator) {
  // Nobody listening: a clear error, not a command sent into the void.
  ChildProcess lonely(cmd({"calibrator", "--send", "reset", "--send-wait", "2"}),
                      path("send0.txt"));
  EXPECT_NE(lonely.wait_for(30s).value_or(0), 0);
  EXPECT_NE(lonely.output().find("no calibrator listening"), std::string::npos) << lonely.output();
  EXPECT_NE(lonely.output().find("waited up to 2 s"), std::string::npos) << lonely.output();

  ChildProcess calibrator(cmd({"calibrator", "--state", path("state.json"), "--reset"}),
                          path("cal.txt"));
  // Motion for far longer than the test waits (it stops the reader itself).
  ChildProcess reader(cmd({"reader", "--sim", "tumble", "--sim-duration", "900", "--speed", "4"}),
                      path("reader.txt"));
  auto count = [&](const std::string& text) {
    return ecompass::test::count_occurrences(calibrator.output(), text);
  };
  ASSERT_TRUE(eventually([&] { return count("calibration #") >= 1; }, 40s)) << calibrator.output();
  auto send = [&](const std::string& what) {
    ChildProcess p(cmd({"calibrator", "--send", what}), path("send_" + what + ".txt"));
    EXPECT_EQ(p.wait_for(30s).value_or(-1), 0) << p.output();
    EXPECT_NE(p.output().find("sent '" + what + "' to 1 calibrator(s)"), std::string::npos)
        << p.output();
  };

  // reset: the calibration is dropped, calibrated samples carry calibration_seq 0 until the
  // calibrator has fitted anew, which it then does from the ongoing motion (a higher seq).
  ChildProcess calibrated(cmd({"echo", "calibrated/mag", "--csv", "--duration", "90"}),
                          path("calibrated.txt"));
  ASSERT_TRUE(
      eventually([&] { return csv_rows(calibrated.output(), "sensor_id").size() >= 10; }, 15s))
      << calibrated.output();
  const std::size_t before = count("calibration #");
  send("reset");
  ASSERT_TRUE(eventually([&] { return count("command: reset (no calibration)") == 1; }, 10s))
      << calibrator.output();
  EXPECT_TRUE(eventually([&] { return count("calibration #") > before; }, 40s))
      << calibrator.output();
  // The calibration_seq column, run-length compressed: nonzero, then 0 after the reset, then
  // the new fit's (higher).
  auto seq_runs = [&] {
    std::vector<unsigned long> seqs;
    for (const auto& r : csv_rows(calibrated.output(), "sensor_id")) {
      const unsigned long v = std::stoul(r.at("calibration_seq"));
      if (seqs.empty() || seqs.back() != v) seqs.push_back(v);
    }
    return seqs;
  };
  // The echo prints what reached it, later than the calibrator logs the fit by however slow the
  // hop is (seconds under a sanitizer): wait for the new fit's samples rather than a fixed time.
  eventually(
      [&] {
        const auto seqs = seq_runs();
        const auto zero = std::find(seqs.begin(), seqs.end(), 0ul);
        return zero != seqs.end() && zero + 1 != seqs.end();
      },
      20s);
  calibrated.stop();
  const std::vector<unsigned long> seqs = seq_runs();
  // (The calibrator may accept further fits before the reset: 1, 2, ..., 0, 3.)
  ASSERT_FALSE(seqs.empty()) << calibrated.output();
  EXPECT_GT(seqs.front(), 0u) << "the echo started after the first calibration";
  const auto reset_at = std::find(seqs.begin(), seqs.end(), 0ul);
  ASSERT_NE(reset_at, seqs.end()) << "no uncalibrated samples after the reset";
  ASSERT_NE(reset_at + 1, seqs.end()) << "no new calibration after the reset";
  EXPECT_GT(*(reset_at + 1), *std::max_element(seqs.begin(), reset_at))
      << "the new calibration's seq";

  send("start-new");
  EXPECT_TRUE(eventually([&] { return count("command: start a new calibration") == 1; }, 10s))
      << calibrator.output();
  send("reload");
  EXPECT_TRUE(eventually([&] { return count("command: reloaded") == 1; }, 10s))
      << calibrator.output();
  reader.stop();
  EXPECT_EQ(calibrator.stop(), 0) << calibrator.output();
}

// A RELOAD of a corrupt state file is refused: the running calibration stays in force and on
// the durable topic, the error names the file, "reloaded" is not claimed, the corrupt file is
// kept aside and the state in force saved again (it used to start clean and rewrite the file
// empty). RESET withdraws the calibration from the durable topic (a late joiner got the dropped
// one) and keeps the previous file as FILE.before-reset.
TEST_F(Pipeline, AReloadOfACorruptStateIsRefusedAndAResetWithdrawsTheCalibration) {
  namespace fs = std::filesystem;
  const std::string state = path("s3.json");
  // Saved on acceptance and on commands only (no periodic save over the truncated file).
  ChildProcess calibrator(cmd({"calibrator", "--state", state, "--sensor-id", "imu0", "--reset",
                               "--save-period", "3600"}),
                          path("cal.txt"));
  ChildProcess reader(cmd({"reader", "--sim", "tumble", "--sim-duration", "900", "--speed", "4"}),
                      path("reader.txt"));
  auto count = [&](const std::string& text) {
    return ecompass::test::count_occurrences(calibrator.output(), text);
  };
  ASSERT_TRUE(eventually([&] { return count("calibration #") >= 1; }, 60s)) << calibrator.output();
  reader.stop();
  std::this_thread::sleep_for(3s);  // a refit in flight lands and is saved
  const std::string good = read_text(state);
  ASSERT_NE(good.find("\"current\":{"), std::string::npos) << good.substr(0, 300);
  auto send = [&](const std::string& what) {
    ChildProcess p(cmd({"calibrator", "--send", what}), path("send_" + what + ".txt"));
    EXPECT_EQ(p.wait_for(30s).value_or(-1), 0) << p.output();
  };
  auto late_calibrations = [&](const std::string& name) {
    ChildProcess late(
        cmd({"echo", "calibration/mag", "--csv", "--samples", "1", "--duration", "5"}), path(name));
    EXPECT_TRUE(late.wait_for(30s).has_value());
    return csv_rows(late.output(), "sensor_id");
  };
  const auto published = late_calibrations("late0.txt");
  ASSERT_EQ(published.size(), 1u);

  { std::ofstream(state, std::ios::trunc) << good.substr(0, good.size() / 2); }
  send("reload");
  ASSERT_TRUE(eventually([&] { return count("command: reload refused") == 1; }, 15s))
      << calibrator.output();
  EXPECT_NE(calibrator.output().find("reload refused: " + state + ": corrupt"), std::string::npos)
      << calibrator.output();
  EXPECT_EQ(count("command: reloaded"), 0u) << calibrator.output();
  EXPECT_EQ(count("starting clean"), 0u) << calibrator.output();
  const auto after_reload = late_calibrations("late1.txt");
  ASSERT_EQ(after_reload.size(), 1u) << "the calibration in force is still offered";
  EXPECT_EQ(after_reload[0].at("seq"), published[0].at("seq"));
  EXPECT_EQ(after_reload[0].at("hard_x"), published[0].at("hard_x"));
  EXPECT_TRUE(
      eventually([&] { return read_text(state).find("\"current\":{") != std::string::npos; }, 10s))
      << "the state in force is saved again, not an empty one";
  std::size_t aside = 0;
  for (const auto& e : fs::directory_iterator(fs::path(state).parent_path()))
    aside += e.path().filename().string().rfind("s3.json.corrupt-", 0) == 0 ? 1 : 0;
  EXPECT_EQ(aside, 1u) << "the corrupt file is kept aside";

  const std::string before_reset = read_text(state);
  send("reset");
  ASSERT_TRUE(eventually([&] { return count("command: reset (no calibration)") == 1; }, 15s))
      << calibrator.output();
  EXPECT_NE(calibrator.output().find("the previous state is kept as " + state + ".before-reset"),
            std::string::npos)
      << calibrator.output();
  EXPECT_EQ(read_text(state + ".before-reset"), before_reset);
  EXPECT_TRUE(eventually(
      [&] { return read_text(state).find("\"current\":null") != std::string::npos; }, 10s));
  EXPECT_TRUE(late_calibrations("late2.txt").empty())
      << "a late joiner still gets the calibration RESET dropped";
  EXPECT_EQ(calibrator.stop(), 0) << calibrator.output();
}

TEST_F(Pipeline, ComponentsOnThreeHostsDeliverCalibratedHeadings) {
  // Reader and a subscriber on host 0, calibrator on host 1, fusion on host 2: three network
  // namespaces on one bridge, so every hop is UDP between "machines" (discovery by multicast).
  std::string why_not;
  if (!ecompass::test::HostNetwork::available(why_not)) GTEST_SKIP() << "three hosts: " << why_not;
  ecompass::test::HostNetwork lan(3);
  ASSERT_TRUE(lan.ok()) << lan.error();
  ChildProcess calibrator(
      lan.on(1, cmd({"calibrator", "--state", path("state.json"), "--reset", "--duration", "90"})),
      path("calibrator.txt"));
  ChildProcess fusion(lan.on(2, cmd({"fusion", "--duration", "90"})), path("fusion.txt"));
  ChildProcess headings(lan.on(0, cmd({"echo", "heading", "--csv", "--duration", "90"})),
                        path("headings.txt"));
  std::this_thread::sleep_for(2s);
  ChildProcess reader(
      lan.on(0, cmd({"reader", "--sim", "tumble", "--sim-duration", "900", "--speed", "4"})),
      path("reader.txt"));
  // The heading subscriber on host 0 sees headings computed on host 2 from samples calibrated on
  // host 1: calibrated (no UNCALIBRATED flag), written by the fusion component.
  auto calibrated_rows = [&] {
    std::size_t n = 0;
    for (const auto& r : csv_rows(headings.output(), "sensor_id")) {
      if ((std::stoul(r.at("status_flags")) & ecompass::HEADING_FLAG_UNCALIBRATED) == 0) ++n;
    }
    return n;
  };
  EXPECT_TRUE(eventually([&] { return calibrated_rows() >= 200; }, 60s))
      << "calibrated headings on host 0: " << calibrated_rows() << "\n"
      << calibrator.output() << fusion.output();
  const auto rows = csv_rows(headings.output(), "sensor_id");
  ASSERT_FALSE(rows.empty());
  EXPECT_NE(rows.back().at("producer").find("fusion-"), std::string::npos)
      << rows.back().at("producer");
  reader.stop();
  headings.stop();
  EXPECT_EQ(fusion.stop(), 0) << fusion.output();
  EXPECT_EQ(calibrator.stop(), 0) << calibrator.output();
}

TEST_F(Pipeline, KillingTheReaderMakesFusionReportStaleInputWithinTheDeadline) {
  ChildProcess calibrator(cmd({"calibrator", "--state", path("s.json"), "--reset"}),
                          path("cal.txt"));
  ChildProcess fusion(cmd({"fusion", "--stale-after", "0.5"}), path("fusion.txt"));
  ChildProcess echo(cmd({"echo", "heading", "--csv", "--duration", "40"}), path("echo.txt"));
  // `ecompass status` listening while the reader dies shows it as LOST (liveliness of its
  // status writer lapses, lease 2 s) or SILENT (no status for 3 s), and the others as live.
  // Started first, so it has discovered the reader long before the kill.
  ChildProcess status(cmd({"status", "--wait", "25"}), path("status.txt"));
  std::this_thread::sleep_for(2s);
  ChildProcess reader(cmd({"reader", "--sim", "drive", "--sim-duration", "60"}),
                      path("reader.txt"));
  const auto reader_started = std::chrono::steady_clock::now();
  ASSERT_TRUE(eventually([&] { return csv_rows(echo.output(), "sensor_id").size() > 200; }, 20s))
      << fusion.output();
  // The reader reports its status once a second; on a loaded host the status tool may need about
  // a second to discover it. Kill it only after it has had time for a few reports, so that the
  // status tool has seen it alive (seen once in CI: killed after 1.2 s, never listed).
  std::this_thread::sleep_until(reader_started + 4s);
  reader.signal(SIGKILL);
  const auto killed = std::chrono::steady_clock::now();
  auto stale_seen = [&] {
    for (const auto& r : csv_rows(echo.output(), "sensor_id")) {
      if (std::stoul(r.at("status_flags")) & 0x20u) return true;  // HEADING_FLAG_STALE_INPUT
    }
    return false;
  };
  ASSERT_TRUE(eventually(stale_seen, 10s)) << fusion.output();
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - killed).count();
  // Deadline 0.5 s; polling and delivery add a little. Generous bound for a loaded 2-core host.
  EXPECT_LT(seconds, 3.0);
  EXPECT_NE(fusion.output().find("stale"), std::string::npos);

  ASSERT_EQ(status.wait_for(40s), 0) << status.output();
  std::map<std::string, std::string> live;  // component kind (id prefix) -> LIVE column
  std::istringstream lines(status.output());
  for (std::string line; std::getline(lines, line);) {
    std::istringstream cols(line);
    std::string id, health, alive;
    cols >> id >> health >> alive;
    for (const char* kind : {"reader", "calibrator", "fusion"}) {
      if (id.rfind(kind, 0) == 0) live[kind] = alive;
    }
  }
  EXPECT_TRUE(live["reader"] == "LOST" || live["reader"] == "SILENT") << status.output();
  EXPECT_EQ(live["calibrator"], "yes") << status.output();
  EXPECT_EQ(live["fusion"], "yes") << status.output();
}

// Two live processes given one --id used to show as one row, flapping between them: status
// marks the id DUPLICATE (each writer it heard from within the last three report periods).
TEST_F(Pipeline, StatusMarksAnIdThatTwoLiveProcessesShare) {
  ChildProcess first(cmd({"fusion", "--id", "fusion-twice"}), path("f1.txt"));
  ChildProcess second(cmd({"fusion", "--id", "fusion-twice"}), path("f2.txt"));
  ChildProcess other(cmd({"fusion", "--id", "fusion-once"}), path("f3.txt"));
  std::string st;
  ASSERT_TRUE(eventually(
      [&] {
        run(cmd({"status", "--wait", "4"}), path("status.txt"));
        st = read_text(path("status.txt"));
        return st.find("fusion-once") != std::string::npos &&
               st.find("DUPLICATE") != std::string::npos;
      },
      40s))
      << st;
  EXPECT_NE(st.find("DUPLICATE: 2 live processes report as 'fusion-twice'"), std::string::npos)
      << st;
  EXPECT_EQ(st.find("report as 'fusion-once'"), std::string::npos) << st;
  first.stop();
  second.stop();
  other.stop();
}

TEST_F(Pipeline, TwoReadersWithDifferentSensorIdsStaySeparateEndToEnd) {
  std::vector<std::unique_ptr<ChildProcess>> procs;
  for (const char* id : {"front", "rear"}) {
    procs.push_back(
        std::make_unique<ChildProcess>(cmd({"calibrator", "--sensor-id", id, "--state",
                                            path(std::string(id) + ".json"), "--reset"}),
                                       path(std::string("cal_") + id + ".txt")));
    procs.push_back(std::make_unique<ChildProcess>(cmd({"fusion", "--sensor-id", id}),
                                                   path(std::string("fus_") + id + ".txt")));
  }
  ChildProcess echo_front(
      cmd({"echo", "heading", "--csv", "--duration", "40", "--sensor-id", "front"}),
      path("front.txt"));
  ChildProcess echo_all(cmd({"echo", "heading", "--csv", "--duration", "40"}), path("all.txt"));
  std::this_thread::sleep_for(2s);
  // front sits still; rear turns on a turntable.
  ChildProcess r1(cmd({"reader", "--sensor-id", "front", "--sim", "static", "--sim-duration", "8"}),
                  path("r1.txt"));
  ChildProcess r2(cmd({"reader", "--sensor-id", "rear", "--sim", "turntable", "--sim-duration", "8",
                       "--seed", "9"}),
                  path("r2.txt"));
  ASSERT_EQ(r1.wait_for(60s).value_or(-1), 0) << r1.output();
  ASSERT_EQ(r2.wait_for(60s).value_or(-1), 0) << r2.output();
  std::this_thread::sleep_for(2s);
  echo_front.stop();
  echo_all.stop();
  std::map<std::string, std::set<std::string>> producers;
  std::map<std::string, std::vector<double>> heading;
  for (const auto& r : csv_rows(echo_all.output(), "sensor_id")) {
    producers[r.at("sensor_id")].insert(r.at("producer"));
    heading[r.at("sensor_id")].push_back(std::stod(r.at("magnetic_heading_deg")));
  }
  ASSERT_EQ(producers.size(), 2u) << echo_all.output().substr(0, 2000);
  ASSERT_EQ(producers["front"].size(), 1u);
  ASSERT_EQ(producers["rear"].size(), 1u);
  EXPECT_NE(*producers["front"].begin(), *producers["rear"].begin());
  for (const auto& r : csv_rows(echo_front.output(), "sensor_id"))
    EXPECT_EQ(r.at("sensor_id"), "front");
  // Spread of the heading from sample `from` on (the still module's start-up transient excluded).
  auto spread = [](const std::vector<double>& v, std::size_t from) {
    double lo = 1e9, hi = -1e9;
    for (std::size_t i = from; i < v.size(); ++i) lo = std::min(lo, v[i]), hi = std::max(hi, v[i]);
    return hi - lo;
  };
  EXPECT_LT(spread(heading["front"], heading["front"].size() / 2), 20.0)
      << "the still module's heading must not follow the turning one";
  EXPECT_GT(spread(heading["rear"], 0), 45.0) << "the turntable module must turn";
}

TEST_F(Pipeline, AStandbyFusionTakesOverWhenTheOwnerDies) {
  ChildProcess calibrator(cmd({"calibrator", "--state", path("s.json"), "--reset"}),
                          path("cal.txt"));
  ChildProcess primary(cmd({"fusion", "--id", "fusion-primary", "--strength", "200"}),
                       path("primary.txt"));
  ChildProcess standby(cmd({"fusion", "--id", "fusion-standby", "--strength", "100"}),
                       path("standby.txt"));
  // Durations far past what the test needs: it ends them itself.
  ChildProcess echo(cmd({"echo", "heading", "--csv", "--duration", "120"}), path("echo.txt"));
  std::this_thread::sleep_for(2s);
  ChildProcess reader(cmd({"reader", "--sim", "static", "--sim-duration", "100"}),
                      path("reader.txt"));
  auto producers_since = [&](std::size_t from) {
    std::map<std::string, int> n;
    const auto rows = csv_rows(echo.output(), "sensor_id");
    for (std::size_t i = from; i < rows.size(); ++i) ++n[rows[i].at("producer")];
    return n;
  };
  // The two fusions start together, but either may publish its first heading seconds after the
  // other (a cold, instrumented process under a sanitizer: in one TSan run the primary had none
  // of the subscriber's rows 100-305): ownership is judged from the subscriber's first row of the
  // primary on, over the next 200 rows.
  std::size_t from = 0;
  ASSERT_TRUE(eventually(
      [&] {
        const auto rows = csv_rows(echo.output(), "sensor_id");
        const auto first = std::find_if(rows.begin(), rows.end(), [](const auto& r) {
          return r.at("producer") == "fusion-primary";
        });
        from = static_cast<std::size_t>(first - rows.begin());
        return first != rows.end() && rows.size() >= from + 200;
      },
      30s))
      << echo.output().substr(0, 500) << primary.output();
  // EXCLUSIVE ownership: the strongest live writer's samples reach the subscriber. Not only its:
  // the heading's 0.5 s deadline hands the instance to the standby whenever the primary misses
  // it, which a loaded machine makes happen (a run under ASan beside a compiler: 119 of ~200 rows
  // from the primary), and the primary takes it back with its next sample. So the primary has
  // most of the rows, not all, and a heading's stamp reaches the subscriber once, from one of the
  // two (shared ownership would deliver every stamp twice; a handover can repeat one).
  auto before = producers_since(from);
  const int rows_before = before["fusion-primary"] + before["fusion-standby"];
  EXPECT_GT(rows_before, 150);
  EXPECT_GT(before["fusion-primary"], rows_before / 2)
      << "standby " << before["fusion-standby"] << " of " << rows_before << " rows";
  std::map<std::string, int> per_stamp;
  const auto rows = csv_rows(echo.output(), "sensor_id");
  for (std::size_t i = from; i < rows.size(); ++i) ++per_stamp[rows[i].at("stamp_s")];
  int repeated = 0;
  for (const auto& [stamp, n] : per_stamp) repeated += n - 1;
  EXPECT_LT(repeated, rows_before / 10) << "stamps delivered more than once";
  primary.signal(SIGKILL);
  const std::size_t at_kill = csv_rows(echo.output(), "sensor_id").size();
  // Once the owner's liveliness lease (2 s) lapses, the standby owns the instance.
  ASSERT_TRUE(eventually([&] { return producers_since(at_kill)["fusion-standby"] > 100; }, 15s))
      << echo.output().substr(0, 500) << standby.output();
}

// A fusion stopped for seconds (SIGSTOP, a paused VM) finds its inputs queued when it runs
// again. Its headings of those instants used to retake the heading from the standby that served
// meanwhile, with stamps 6 s old (a 64 deg jump into the past, flagged as fresh). They are
// withheld now (component/late_delivery.hpp), so a subscriber's stamps go back by at most the
// 1 s that LateDelivery allows.
TEST_F(Pipeline, AFusionResumedAfterAStallDoesNotRepublishItsBacklog) {
  // Under a sanitizer the fusion runs behind real time (its inputs queue up without a stall), so
  // the delay that marks a backlog marks every sample: the bound below measures nothing there
  // (TSan: a 7.4 s step back after the 6 s stop).
  if (ecompass::test::time_scale() > 1)
    GTEST_SKIP() << "a stall's backlog is not told from a sanitizer's slowdown (time scale "
                 << ecompass::test::time_scale() << "); runs in the normal suite";
  ChildProcess calibrator(cmd({"calibrator", "--state", path("s.json"), "--reset"}),
                          path("cal.txt"));
  ChildProcess owner(cmd({"fusion", "--id", "fusion-owner", "--strength", "200"}),
                     path("owner.txt"));
  ChildProcess standby(cmd({"fusion", "--id", "fusion-standby", "--strength", "100"}),
                       path("standby.txt"));
  ChildProcess echo(cmd({"echo", "heading", "--csv"}), path("echo.txt"));
  ChildProcess reader(cmd({"reader", "--sim", "turntable", "--sim-duration", "3600"}),
                      path("reader.txt"));
  ecompass::test::HeadingLog headings(path("echo.txt"));
  const auto from = [](const std::string& id) {
    return [id](const ecompass::test::HeadingRow& r) { return r.producer == id; };
  };
  const auto started = std::chrono::steady_clock::now();
  ASSERT_TRUE(ecompass::test::eventually(
      [&] {
        return headings.count(started, from("fusion-owner")) >= 20 &&
               standby.output().find("first sample") != std::string::npos;
      },
      60000ms))
      << owner.output() << standby.output();
  owner.signal(SIGSTOP);
  std::this_thread::sleep_for(6s);
  owner.signal(SIGCONT);
  const auto resumed = std::chrono::steady_clock::now();
  ASSERT_TRUE(ecompass::test::eventually(
      [&] { return headings.count(resumed, from("fusion-owner")) >= 50; }, 60000ms))
      << owner.output();
  echo.stop();
  double previous = 0.0, worst_back = 0.0;
  for (const auto& r : csv_rows(echo.output(), "sensor_id")) {
    const double stamp = std::stod(r.at("stamp_s"));
    worst_back = std::max(worst_back, previous - stamp);
    previous = std::max(previous, stamp);
  }
  EXPECT_LT(worst_back, 1.5) << "the resumed fusion's backlog reached the subscriber";
  EXPECT_NE(owner.output().find("inputs arrive late"), std::string::npos) << owner.output();
}

TEST_F(Pipeline, TheStandbyFusionTakesOverEveryTimeTheOwnerIsKilled) {
  // Kill the owning fusion (SIGKILL) ECOMPASS_FAILOVER_KILLS times (default 10), each time
  // measuring the gap until the standby's heading reaches a subscriber. The standby then owns the
  // heading and a new, weaker standby is started for the next round (strengths fall from round to
  // round: a new fusion stronger than the owner would take the heading over when it starts, which
  // is not the failover measured here). Gaps are printed, not bounded.
  const char* env = std::getenv("ECOMPASS_FAILOVER_KILLS");
  const int kills = env != nullptr && std::atoi(env) > 0 ? std::atoi(env) : 10;
  ChildProcess calibrator(cmd({"calibrator", "--state", path("s.json"), "--reset"}),
                          path("cal.txt"));
  ChildProcess echo(cmd({"echo", "heading", "--csv"}), path("echo.txt"));
  ChildProcess reader(cmd({"reader", "--sim", "static", "--sim-duration", "3600"}),
                      path("reader.txt"));
  ecompass::test::HeadingLog headings(path("echo.txt"));
  auto fusion = [&](int n) {
    return std::make_unique<ChildProcess>(
        cmd({"fusion", "--id", "fusion-" + std::to_string(n), "--strength",
             std::to_string(100 + 10 * (kills + 1 - n))}),
        path("fusion" + std::to_string(n) + ".txt"));
  };
  auto from = [](int n) {
    return [id = "fusion-" + std::to_string(n)](const ecompass::test::HeadingRow& r) {
      return r.producer == id;
    };
  };
  auto owner = fusion(0);
  auto standby = fusion(1);
  const auto started = std::chrono::steady_clock::now();
  ASSERT_TRUE(
      ecompass::test::eventually([&] { return headings.count(started, from(0)) >= 20; }, 60000ms))
      << "the strongest fusion never delivered\n"
      << owner->output();
  std::vector<double> gaps;
  for (int round = 1; round <= kills; ++round) {
    // The standby has its inputs (it would be ready to take over).
    ASSERT_TRUE(ecompass::test::eventually(
        [&] { return standby->output().find("first sample") != std::string::npos; }, 60000ms))
        << standby->output();
    owner->signal(SIGKILL);
    const auto killed = std::chrono::steady_clock::now();
    owner->wait_for(5s);
    ASSERT_TRUE(ecompass::test::eventually(
        [&] { return headings.first(killed, from(round)).has_value(); }, 60000ms))
        << "round " << round << ": the standby's headings never came\n"
        << standby->output();
    gaps.push_back(
        std::chrono::duration<double>(headings.first(killed, from(round))->seen - killed).count());
    owner = std::move(standby);
    standby = fusion(round + 1);
  }
  std::string each;
  for (const double g : gaps) each += (each.empty() ? "" : " ") + std::to_string(g).substr(0, 5);
  std::vector<double> sorted = gaps;
  std::sort(sorted.begin(), sorted.end());
  std::printf(
      "[ figures ] owning fusion killed %zu times: gap until the standby's heading p50 %.2f s, "
      "max %.2f s (each: %s)\n",
      sorted.size(), sorted[sorted.size() / 2], sorted.back(), each.c_str());
}

TEST_F(Pipeline, CycloneDdsSubscribesToHeadingAndFeedsRawSamples) {
  if (!std::getenv("ECOMPASS_NETNS")) {
    GTEST_SKIP() << "Cyclone DDS discovery needs the private namespace with loopback multicast "
                    "(run through tests/support/in_private_netns.sh)";
  }
  const std::string cyc_sub = bin("cyclone_heading_sub"), cyc_pub = bin("cyclone_raw_pub");
  ChildProcess calibrator(
      cmd({"calibrator", "--sensor-id", "cyc", "--state", path("c.json"), "--reset"}),
      path("cal.txt"));
  ChildProcess fusion(cmd({"fusion", "--sensor-id", "cyc"}), path("fusion.txt"));
  ChildProcess cyclone_reader({cyc_sub, "cyc", "50", "40"}, path("cyc_sub.txt"));
  std::this_thread::sleep_for(2s);
  // A Cyclone writer holds a still, level module pointing at 120 deg.
  ChildProcess cyclone_writer({cyc_pub, "cyc", "120", "100", "8"}, path("cyc_pub.txt"));
  ASSERT_EQ(cyclone_reader.wait_for(60s).value_or(-1), 0)
      << cyclone_reader.output() << "\n--- fusion:\n"
      << fusion.output();
  EXPECT_EQ(cyclone_writer.wait_for(30s).value_or(-1), 0) << cyclone_writer.output();
  // The Fast DDS fusion processed the Cyclone samples, and Cyclone read the result.
  std::istringstream in(cyclone_reader.output());
  std::string line;
  int n = 0;
  double last = std::numeric_limits<double>::quiet_NaN();
  while (std::getline(in, line)) {
    if (line.rfind("heading ", 0) != 0) continue;
    ++n;
    last = std::stod(line.substr(line.find("deg=") + 4));
    EXPECT_NE(line.find("producer=fusion-"), std::string::npos) << line;
  }
  EXPECT_EQ(n, 50);
  EXPECT_NEAR(wrap180(last - 120.0), 0.0, 3.0) << "heading of the Cyclone-fed module";
}

}  // namespace
