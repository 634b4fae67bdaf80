// `ecompass reader --candump` against hostile logs, through the real command (it talks DDS, so
// ctest runs it confined like every DDS test): /dev/zero stops at the line bound instead of
// growing memory until bad_alloc, and a paced log with an hour-long gap still honours SIGTERM.
#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "process.hpp"

namespace {

using ecompass::test::ChildProcess;
using Clock = std::chrono::steady_clock;

class ReaderCandump : public ecompass::test::ProcessTest {};

// Waits until `p` printed `text` (or ended); false after `limit`.
bool wait_for_output(ChildProcess& p, const std::string& text, std::chrono::seconds limit) {
  const auto until = Clock::now() + limit;
  while (Clock::now() < until) {
    if (p.output().find(text) != std::string::npos) return true;
    if (!p.running()) return p.output().find(text) != std::string::npos;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

}  // namespace

TEST_F(ReaderCandump, DevZeroEndsAtTheLineBound) {
  ChildProcess reader(cmd({"reader", "--candump", "/dev/zero", "--wait-subscribers", "0"}),
                      path("reader.txt"));
  const auto rc = reader.wait_for(std::chrono::seconds(60));
  ASSERT_TRUE(rc) << "reader --candump /dev/zero did not end: " << reader.output();
  EXPECT_NE(reader.output().find("/dev/zero:1: line longer than 4096 bytes"), std::string::npos)
      << reader.output();
  EXPECT_EQ(*rc, 1) << "a log that cannot be read to its end is a failed replay: "
                    << reader.output();
}

TEST_F(ReaderCandump, APacedLogWithAnHourLongGapStillStopsOnSigterm) {
  {
    std::ofstream log(path("gap.log"));
    log << "(1700000000.000000) can0 7FF#00\n"
        << "(1700003600.000000) can0 7FF#01\n";  // due an hour later when paced
  }
  ChildProcess reader(
      cmd({"reader", "--candump", path("gap.log"), "--pace", "--wait-subscribers", "0"}),
      path("reader.txt"));
  ASSERT_TRUE(wait_for_output(reader, "reading candump", std::chrono::seconds(60)))
      << reader.output();
  // The wait is said (it looked like a hang): line 2's frame is due in an hour.
  EXPECT_TRUE(wait_for_output(reader, "line 2's frame is due in 3600 s", std::chrono::seconds(30)))
      << reader.output();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // into the wait for the 2nd frame
  ASSERT_TRUE(reader.running()) << reader.output();
  const auto t0 = Clock::now();
  reader.signal(SIGTERM);
  const auto rc = reader.wait_for(std::chrono::seconds(30));
  const double took = std::chrono::duration<double>(Clock::now() - t0).count();
  ASSERT_TRUE(rc) << "SIGTERM not honoured within 30 s: " << reader.output();
  std::printf("reader stopped %.2f s after SIGTERM (the frame source returns every 100 ms)\n",
              took);
  EXPECT_EQ(*rc, 0) << reader.output();
  // Within a second on a quiet machine; 5 s leaves room for DDS teardown on a loaded one (it
  // used to wait for the hour).
  EXPECT_LT(took, 5.0) << reader.output();
}

// A gap the steady clock cannot count at the chosen speed (1e7 s at 0.001 is 1e10 s, past int64
// nanoseconds) waits until stopped; the unchecked conversion was undefined behaviour and sent the
// frame at once while the log said "waiting". And --speed 0 with --pace (it replayed at 1x).
TEST_F(ReaderCandump, AGapPastTheClocksRangeWaitsAndSpeedZeroIsNotAPace) {
  {
    std::ofstream log(path("far.log"));
    log << "(1700000000.000000) can0 7FF#00\n"
        << "(1710000000.000000) can0 7FF#01\n";
  }
  ChildProcess reader(cmd({"reader", "--candump", path("far.log"), "--pace", "--speed", "0.001",
                           "--wait-subscribers", "0", "--duration", "3"}),
                      path("reader.txt"));
  ASSERT_EQ(reader.wait_for(std::chrono::seconds(60)).value_or(-1), 0) << reader.output();
  EXPECT_NE(reader.output().find("stopped: 1 frames"), std::string::npos) << reader.output();
  EXPECT_EQ(reader.output().find("end of input"), std::string::npos) << reader.output();
  ChildProcess zero(cmd({"reader", "--candump", path("far.log"), "--pace", "--speed", "0",
                         "--wait-subscribers", "0", "--duration", "3"}),
                    path("zero.txt"));
  EXPECT_EQ(zero.wait_for(std::chrono::seconds(60)).value_or(-1), 2) << zero.output();
  EXPECT_NE(zero.output().find("--pace needs --speed > 0"), std::string::npos) << zero.output();
}

// A magnetometer frame stamped in 2096 among a simulated log's. Refused by its CRC, it no longer
// sets its stream's clock (the rest of the magnetometer stream used to be dropped, exit 0). Valid
// and first, it does, and the replay fails: the stream kept 1 of its records.
TEST_F(ReaderCandump, OneFrameStampedFarAheadDoesNotTakeItsStreamWithIt) {
  ChildProcess sim(
      cmd({"sim", "--scenario", "static", "--duration", "1", "--output", path("base.log")}),
      path("sim.txt"));
  ASSERT_EQ(sim.wait_for(std::chrono::seconds(60)).value_or(-1), 0) << sim.output();
  std::vector<std::string> lines;
  {
    std::ifstream in(path("base.log"));
    for (std::string l; std::getline(in, l);) lines.push_back(l);
  }
  std::string first_mag;
  for (const auto& l : lines)
    if (first_mag.empty() && l.find(" can0 110#") != std::string::npos) first_mag = l;
  ASSERT_FALSE(first_mag.empty());
  const std::string ahead = "(4000000000.000000)" + first_mag.substr(first_mag.find(')') + 1);
  {
    std::ofstream corrupt(path("corrupt.log"));
    std::ofstream valid(path("valid.log"));
    valid << ahead << '\n';
    for (std::size_t i = 0; i < lines.size(); ++i) {
      corrupt << lines[i] << '\n';
      if (i == 30) corrupt << "(4000000000.000000) can0 110#FFFFFFFFFFFFFFFF\n";
      valid << lines[i] << '\n';
    }
  }
  auto replay = [&](const std::string& name) {
    ChildProcess reader(
        cmd({"reader", "--candump", path(name + ".log"), "--wait-subscribers", "0"}),
        path(name + ".txt"));
    const int rc = reader.wait_for(std::chrono::seconds(60)).value_or(-1);
    return std::make_pair(rc, reader.output());
  };
  const auto [rc, out] = replay("corrupt");
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("end of input"), std::string::npos) << out;
  EXPECT_EQ(out.find("time_not_increasing"), std::string::npos) << out;
  EXPECT_EQ(out.find("not after"), std::string::npos) << out;
  const auto [vrc, vout] = replay("valid");
  EXPECT_EQ(vrc, 1) << vout;
  EXPECT_NE(vout.find("valid.log: can0 110: "), std::string::npos) << vout;
  EXPECT_NE(vout.find("its time is broken"), std::string::npos) << vout;
  // The end line counts them (it used to give the frames decoded only).
  EXPECT_NE(vout.find(", 100 records dropped as not in time order"), std::string::npos) << vout;
}

TEST_F(ReaderCandump, StrictDbcRefusesAHarmlessBrokenLineTheDefaultSkips) {
  {
    std::ifstream in(std::string(ECOMPASS_SOURCE_DIR) + "/deploy/can/ecompass_module_classic.dbc");
    std::ofstream out(path("car.dbc"));
    out << in.rdbuf() << "\nVAL_ 273 ACC_STATUS 0 \"Ok\"\n";  // its ';' missing, at the end
    std::ofstream(path("empty.log")) << "";
  }
  const std::string line = std::to_string(
      ecompass::test::count_occurrences(ecompass::test::read_text(path("car.dbc")), "\n"));
  ChildProcess strict(cmd({"reader", "--candump", path("empty.log"), "--dbc", path("car.dbc"),
                           "--strict-dbc", "--wait-subscribers", "0"}),
                      path("strict.txt"));
  const auto src = strict.wait_for(std::chrono::seconds(60));
  ASSERT_TRUE(src);
  EXPECT_EQ(*src, 1) << strict.output();
  EXPECT_NE(strict.output().find("car.dbc:" + line + ": VAL_ statement not terminated by ';'"),
            std::string::npos)
      << strict.output();
  ChildProcess tolerant(cmd({"reader", "--candump", path("empty.log"), "--dbc", path("car.dbc"),
                             "--wait-subscribers", "0"}),
                        path("tolerant.txt"));
  const auto trc = tolerant.wait_for(std::chrono::seconds(60));
  ASSERT_TRUE(trc);
  EXPECT_EQ(*trc, 0) << tolerant.output();
  EXPECT_NE(tolerant.output().find("car.dbc:" + line + ": skipped VAL_"), std::string::npos)
      << tolerant.output();
  EXPECT_NE(tolerant.output().find("1 malformed statement(s) skipped in all"), std::string::npos)
      << tolerant.output();
}

// The key each module is published under is settled at start: two modules under one key (an
// unnamed module takes --sensor-id, and another was named the same) merged two sensors into one
// stream without a word; a key the calibrator cannot name a state file after was published and
// then dropped there, every sample, also without a word.
TEST_F(ReaderCandump, AModuleKeyThatMergesSensorsOrThatTheCalibratorRefusesIsRefused) {
  std::ofstream(path("empty.log")) << "";
  std::ofstream(path("clash.yaml"))
      << "modules:\n"
         "  - sensor_id: 1\n"
         "    messages:\n"
         "      - message: ECOMPASS_MAG\n"
         "        sensors: [{kind: mag, unit: uT, axes: [MAG_X, MAG_Y, MAG_Z]}]\n"
         "  - sensor_id: 2\n"
         "    name: front\n"
         "    messages:\n"
         "      - message: ECOMPASS_ACCEL\n"
         "        sensors: [{kind: accel, unit: g, axes: [ACC_X, ACC_Y, ACC_Z]}]\n";
  const auto run = [&](std::vector<std::string> args, const std::string& log) {
    std::vector<std::string> all =
        cmd({"reader", "--candump", path("empty.log"), "--wait-subscribers", "0"});
    all.insert(all.end(), args.begin(), args.end());
    ChildProcess p(all, path(log));
    const auto rc = p.wait_for(std::chrono::seconds(60));
    return std::make_pair(rc.value_or(-1), p.output());
  };
  auto [rc, out] = run({"--mapping", path("clash.yaml"), "--sensor-id", "front"}, "clash.txt");
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find("modules[1] (sensor_id 2) would publish as 'front' (its name), as "
                     "modules[0] does: two sensors in one stream"),
            std::string::npos)
      << out;
  std::tie(rc, out) = run({"--mapping", path("clash.yaml")}, "apart.txt");  // imu0 and front
  EXPECT_EQ(rc, 0) << out;
  // The start line names every key published (it named --sensor-id alone).
  EXPECT_NE(out.find("publishing sensors 'imu0', 'front' on domain"), std::string::npos) << out;
  std::tie(rc, out) = run({"--sensor-id", "../x"}, "unsafe.txt");
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find("would publish as '../x' (--sensor-id, as the first unnamed module): a "
                     "sensor_id must be 1-32 letters, digits"),
            std::string::npos)
      << out;
}

// A whole log read without one sample published (here CAN FD frames read as classic ones) is a
// failed replay, as `decode` says of it: it ended "0 samples published" with exit 0.
TEST_F(ReaderCandump, ALogOfWhichNothingDecodesIsAFailedReplay) {
  ChildProcess sim(cmd({"sim", "--fd", "--duration", "1", "--output", path("fd.log")}),
                   path("sim.txt"));
  ASSERT_EQ(sim.wait_for(std::chrono::seconds(60)).value_or(-1), 0) << sim.output();
  ChildProcess reader(cmd({"reader", "--candump", path("fd.log"), "--wait-subscribers", "0"}),
                      path("reader.txt"));
  const auto rc = reader.wait_for(std::chrono::seconds(60));
  ASSERT_TRUE(rc) << reader.output();
  EXPECT_EQ(*rc, 1) << reader.output();
  EXPECT_NE(reader.output().find("replay failed: no sensor sample decoded from 200 frames (200 of "
                                 "unknown id"),
            std::string::npos)
      << reader.output();
  EXPECT_NE(reader.output().find("needs --fd"), std::string::npos) << reader.output();
  ChildProcess fd(cmd({"reader", "--candump", path("fd.log"), "--fd", "--wait-subscribers", "0"}),
                  path("fd.txt"));
  EXPECT_EQ(fd.wait_for(std::chrono::seconds(60)).value_or(-1), 0) << fd.output();
}

// --duration counts from the start and bounds the wait for subscribers too (an hour's wait ran
// past it, then said "after 3600.0 s"); a sped-up simulator that will stamp samples more than
// 60 s ahead of the clock (the calibrator and fusion refuse them then) says so at start.
TEST_F(ReaderCandump, DurationBoundsTheWaitAndASimRunningAheadIsNamed) {
  std::ofstream(path("empty.log")) << "";
  const auto start = Clock::now();
  ChildProcess wait(cmd({"reader", "--candump", path("empty.log"), "--wait-subscribers", "3600",
                         "--duration", "2"}),
                    path("wait.txt"));
  ASSERT_TRUE(wait.wait_for(std::chrono::seconds(60))) << wait.output();
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - start).count(), 30.0);
  EXPECT_NE(wait.output().find("not every raw topic has a subscriber after 2."), std::string::npos)
      << wait.output();
  ChildProcess ahead(cmd({"reader", "--sim", "static", "--sim-duration", "200", "--speed", "10",
                          "--duration", "8", "--wait-subscribers", "0"}),
                     path("ahead.txt"));
  ASSERT_TRUE(ahead.wait_for(std::chrono::seconds(60))) << ahead.output();
  EXPECT_NE(ahead.output().find("after 7 s they are more than 60 s ahead"), std::string::npos)
      << ahead.output();
  ChildProcess in_time(cmd({"reader", "--sim", "static", "--sim-duration", "200", "--speed", "10",
                            "--duration", "2", "--wait-subscribers", "0"}),
                       path("in_time.txt"));
  ASSERT_TRUE(in_time.wait_for(std::chrono::seconds(60))) << in_time.output();
  EXPECT_EQ(in_time.output().find("ahead of this host's clock"), std::string::npos)
      << in_time.output();
}
