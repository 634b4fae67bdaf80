// DDS Security between processes (confined to a private network namespace by ctest): material
// from deploy/security/make_security.sh; a secured reader's raw samples reach a secured echo,
// while an unsecured echo and an echo with another CA's identity get none, and an unsecured
// writer's samples do not reach the secured echo; missing material is
// a clear error with a non-zero exit. Between two namespaces joined by a veth pair, a packet
// capture shows the topic name and sample keys unsecured and neither secured.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "host_network.hpp"
#include "process.hpp"
#include "scoped_env.hpp"

namespace {
using ecompass::test::bin;
using ecompass::test::ChildProcess;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

using ecompass::test::have_program;

// Data rows of `sensor` that `ecompass echo --csv` printed (after the "sensor_id,..." header).
std::size_t csv_rows(const std::string& text, const std::string& sensor = "imu0") {
  const auto rows = ecompass::test::csv_rows(text, "sensor_id");
  return static_cast<std::size_t>(std::count_if(
      rows.begin(), rows.end(), [&](const auto& row) { return row.at("sensor_id") == sensor; }));
}

// Seconds from `start` until `echo` printed its first row (nullopt if none within `timeout`).
std::optional<double> first_row_after(ChildProcess& echo, Clock::time_point start,
                                      std::chrono::seconds timeout) {
  while (Clock::now() - start < timeout) {
    if (csv_rows(echo.output()) > 0) {
      return std::chrono::duration<double>(Clock::now() - start).count();
    }
    std::this_thread::sleep_for(20ms);
  }
  return std::nullopt;
}

class Security : public ecompass::test::ProcessTest {
 protected:
  void SetUp() override {
    if (!have_program("openssl")) GTEST_SKIP() << "openssl not installed (Debian package openssl)";
  }
  void TearDown() override {
    std::error_code ec;
    if (!HasFailure())
      std::filesystem::remove_all(dir_, ec);
    else
      std::printf("work files kept in %s\n", dir_.c_str());
  }

  // Runs make_security.sh into `out` (for this test's domain) and returns its exit status.
  int make_security(const std::string& out, std::vector<std::string> extra = {}) {
    std::vector<std::string> argv{
        "/bin/sh", std::string(ECOMPASS_SOURCE_DIR) + "/deploy/security/make_security.sh", out};
    if (const char* d = std::getenv("ECOMPASS_DOMAIN"); d != nullptr && *d) {
      argv.insert(argv.end(), {"--domain", d});
    }
    argv.insert(argv.end(), extra.begin(), extra.end());
    ChildProcess p(argv, out + ".log");
    return p.wait_for(60s).value_or(-1);
  }
};

TEST_F(Security, SecuredSamplesArriveOnlyAtSecuredParticipants) {
  const std::string sec = path("sec");
  ASSERT_EQ(make_security(sec), 0) << ecompass::test::read_text(sec + ".log");
  // An identity from another CA: valid on its own, not trusted by `sec`.
  const std::string foreign = path("foreign");
  ASSERT_EQ(make_security(foreign, {"--component", "tools"}), 0)
      << ecompass::test::read_text(foreign + ".log");

  // The unsecured and foreign echoes start first and run past the secured samples' first
  // arrival, so they would have seen samples had any been readable to them.
  ChildProcess plain(cmd({"echo", "ecompass/raw/mag", "--csv", "--duration", "8"}),
                     path("plain.txt"));
  ChildProcess other(
      cmd({"echo", "ecompass/raw/mag", "--csv", "--duration", "8", "--security", foreign}),
      path("other.txt"));
  // An unsecured reader under another key: the unsecured echo gets it (so that echo works), the
  // secured one must not.
  ChildProcess intruder(cmd({"reader", "--sim", "static", "--sim-duration", "20",
                             "--wait-subscribers", "0", "--sensor-id", "intruder"}),
                        path("intruder.txt"));
  ChildProcess secured(cmd({"echo", "ecompass/raw/mag", "--csv", "--samples", "300", "--duration",
                            "30", "--security", sec}),
                       path("secured.txt"));
  // Match time: from the reader's start (the echoes already run) to the first sample received.
  std::this_thread::sleep_for(1s);
  const auto reader_start = Clock::now();
  ChildProcess reader(cmd({"reader", "--sim", "static", "--sim-duration", "20",
                           "--wait-subscribers", "0", "--security", sec}),
                      path("reader.txt"));

  const auto first = first_row_after(secured, reader_start, 25s);
  ASSERT_TRUE(first.has_value()) << "no secured sample\nreader:\n"
                                 << reader.output() << "\necho:\n"
                                 << secured.output();
  std::printf("[ figure ] secured: first raw/mag sample %.2f s after the reader started\n", *first);
  ASSERT_EQ(secured.wait_for(30s).value_or(-1), 0) << secured.output();
  EXPECT_EQ(csv_rows(secured.output()), 300u);
  EXPECT_EQ(csv_rows(secured.output(), "intruder"), 0u)
      << "unsecured data reached a secured reader";

  ASSERT_EQ(plain.wait_for(20s).value_or(-1), 0) << plain.output();
  ASSERT_EQ(other.wait_for(20s).value_or(-1), 0) << other.output();
  EXPECT_EQ(csv_rows(plain.output()), 0u) << "an unsecured participant read secured data";
  EXPECT_EQ(csv_rows(other.output()), 0u) << "a participant of another CA read secured data";
  EXPECT_GT(csv_rows(plain.output(), "intruder"), 0u)
      << "the unsecured echo received nothing at all\n"
      << intruder.output();
  EXPECT_TRUE(reader.running()) << reader.output();
  reader.stop();
  intruder.stop();

  // The same exchange unsecured, for the match-time figure (not asserted: a noisy host).
  ChildProcess echo2(
      cmd({"echo", "ecompass/raw/mag", "--csv", "--samples", "5", "--duration", "20"}),
      path("echo2.txt"));
  std::this_thread::sleep_for(1s);  // the echo runs first, as above
  const auto start_plain = Clock::now();
  ChildProcess reader2(
      cmd({"reader", "--sim", "static", "--sim-duration", "10", "--wait-subscribers", "0"}),
      path("reader2.txt"));
  const auto first_plain = first_row_after(echo2, start_plain, 15s);
  ASSERT_TRUE(first_plain.has_value()) << echo2.output() << reader2.output();
  std::printf("[ figure ] unsecured: first raw/mag sample %.2f s after the reader started\n",
              *first_plain);
}

TEST_F(Security, MissingMaterialIsAClearErrorWithNonZeroExit) {
  const std::string missing = path("does-not-exist");
  ChildProcess reader(
      cmd({"reader", "--sim", "static", "--sim-duration", "2", "--security", missing}),
      path("reader.txt"));
  const auto rc = reader.wait_for(30s);
  ASSERT_TRUE(rc.has_value());
  EXPECT_NE(*rc, 0);
  EXPECT_NE(reader.output().find("DDS Security directory not found: " + missing), std::string::npos)
      << reader.output();

  // A directory whose tools identity lacks its permissions: the message names that file; the
  // environment variable works like --security.
  const std::string sec = path("sec");
  ASSERT_EQ(make_security(sec, {"--component", "tools"}), 0)
      << ecompass::test::read_text(sec + ".log");
  std::filesystem::remove(sec + "/tools/permissions.p7s");
  ecompass::test::ScopedEnv security("ECOMPASS_SECURITY");
  security.set(sec);
  ChildProcess echo(cmd({"echo", "ecompass/raw/mag", "--duration", "2"}), path("echo.txt"));
  security.restore();
  const auto echo_rc = echo.wait_for(30s);
  ASSERT_TRUE(echo_rc.has_value());
  EXPECT_NE(*echo_rc, 0);
  EXPECT_NE(echo.output().find("DDS Security file missing: " + sec + "/tools/permissions.p7s"),
            std::string::npos)
      << echo.output();

  // The generator refuses to replace an existing CA without --force.
  EXPECT_NE(make_security(sec), 0);
  EXPECT_NE(ecompass::test::read_text(sec + ".log").find("already exists; use --force"),
            std::string::npos)
      << ecompass::test::read_text(sec + ".log");
}

TEST_F(Security, EachIdentityUsesOnlyItsOwnTopics) {
  // Least privilege (make_security.sh): the reader publishes only raw samples and status, the
  // fusion only the heading and status, the tools read and send calibration commands. The
  // positive side (reader publishes raw/mag, tools read it) is the first test above.
  const std::string sec = path("sec");
  ASSERT_EQ(make_security(sec), 0) << ecompass::test::read_text(sec + ".log");
  struct Case {
    std::vector<std::string> args;
    std::string expected;
  };
  const Case cases[] = {
      {{"reader", "--sim", "static", "--sim-duration", "5", "--wait-subscribers", "0",
        "--security-identity", "fusion"},
       "cannot create DataWriter on ecompass/raw/mag (DDS Security: identity 'fusion' may not "
       "publish it?"},
      {{"echo", "ecompass/heading", "--duration", "5", "--security-identity", "reader"},
       "cannot create DataReader on ecompass/heading (DDS Security: identity 'reader' may not "
       "subscribe it?"},
      {{"calibrator", "--send", "reset", "--security-identity", "calibrator"},
       "cannot create DataWriter on ecompass/calibration/command (DDS Security: identity "
       "'calibrator'"},
      {{"reader", "--sim", "static", "--sim-duration", "5", "--wait-subscribers", "0",
        "--security-identity", "tools"},
       "cannot create DataWriter on ecompass/raw/mag (DDS Security: identity 'tools' may not "
       "publish it?"},
  };
  int i = 0;
  for (const Case& c : cases) {
    std::vector<std::string> argv = cmd({});
    argv.insert(argv.end(), c.args.begin(), c.args.end());
    argv.insert(argv.end(), {"--security", sec});
    ChildProcess p(argv, path("denied" + std::to_string(i++) + ".txt"));
    const auto rc = p.wait_for(30s);
    ASSERT_TRUE(rc.has_value()) << c.args[0] << " did not stop:\n" << p.output();
    EXPECT_NE(*rc, 0) << p.output();
    EXPECT_NE(p.output().find(c.expected), std::string::npos) << p.output();
  }
}

TEST_F(Security, TheRos2TopicsArePermittedAndProtectedLikeTheNativeOnes) {
  // --ros2 adds rt/ecompass/* writers: the reader's identity may create them, a tool may read
  // them, and an unsecured participant sees none of their samples.
  const std::string sec = path("sec");
  ASSERT_EQ(make_security(sec), 0) << ecompass::test::read_text(sec + ".log");
  ChildProcess plain(cmd({"echo", "rt/ecompass/imu_raw", "--duration", "12"}), path("plain.txt"));
  ChildProcess secured(
      cmd({"echo", "rt/ecompass/imu_raw", "--samples", "3", "--duration", "30", "--security", sec}),
      path("secured.txt"));
  ChildProcess reader(
      cmd({"reader", "--ros2", "--sim", "static", "--sim-duration", "20", "--security", sec}),
      path("reader.txt"));
  ASSERT_EQ(secured.wait_for(60s).value_or(-1), 0) << secured.output() << reader.output();
  EXPECT_EQ(ecompass::test::count_occurrences(secured.output(), "[imu_link]"), 3u)
      << secured.output();
  plain.wait_for(30s);
  EXPECT_EQ(ecompass::test::count_occurrences(plain.output(), "[imu_link]"), 0u) << plain.output();
  reader.stop();
  EXPECT_EQ(reader.output().find("cannot create DataWriter"), std::string::npos) << reader.output();
}

TEST_F(Security, TheWholePipelineRunsSecuredWithEachComponentsOwnIdentity) {
  // The permissions are enough for real work: demo runs reader, calibrator and fusion, each
  // as its own identity, and reads heading, calibration and status as tools.
  const std::string sec = path("sec");
  ASSERT_EQ(make_security(sec), 0) << ecompass::test::read_text(sec + ".log");
  // Longer under a sanitizer, where every identity's handshakes take several times longer.
  const int scale = ecompass::test::time_scale();
  ChildProcess demo(cmd({"demo", "--duration", std::to_string(20 * scale), "--security", sec}),
                    path("demo.txt"));
  ASSERT_EQ(demo.wait_for(60s * scale).value_or(-1), 0) << demo.output();
  const std::string out = demo.output();
  const auto at = out.find("heading RMS error against the truth after calibration");
  ASSERT_NE(at, std::string::npos) << "no calibrated heading reached the demo:\n" << out;
  std::printf("[ figure ] secured demo: %s\n", out.substr(out.rfind("demo finished", at)).c_str());
}

bool contains(const std::string& haystack, const std::string& needle) {
  return haystack.find(needle) != std::string::npos;
}

using ecompass::test::count_occurrences;

TEST_F(Security, ACaptureBetweenTwoHostsShowsNoTopicNameOrSampleInClear) {
  if (!have_program("tcpdump")) GTEST_SKIP() << "tcpdump not installed";
  std::string why_not;
  if (!ecompass::test::HostNetwork::available(why_not)) GTEST_SKIP() << "two hosts: " << why_not;
  ecompass::test::HostNetwork hosts(2);
  ASSERT_TRUE(hosts.ok()) << hosts.error();
  const std::string sec = path("sec");
  ASSERT_EQ(make_security(sec), 0) << ecompass::test::read_text(sec + ".log");

  // Echo on host A, reader on host B, tcpdump on A's end of the link; returns the capture.
  auto exchange = [&](const std::string& name, bool secured) {
    std::vector<std::string> security;
    if (secured) security = {"--security", sec};
    const std::string pcap = path(name + ".pcap");
    ChildProcess capture(hosts.on(0, {"tcpdump", "-i", ecompass::test::HostNetwork::kInterface,
                                      "--immediate-mode", "-U", "-Z", "root", "-w", pcap}),
                         path(name + "_tcpdump.txt"));
    const auto until = Clock::now() + 10s;
    while (!contains(capture.output(), "listening on") && capture.running() &&
           Clock::now() < until) {
      std::this_thread::sleep_for(20ms);
    }
    EXPECT_TRUE(contains(capture.output(), "listening on")) << capture.output();
    auto echo_args =
        cmd({"echo", "ecompass/raw/mag", "--csv", "--samples", "20", "--duration", "20"});
    echo_args.insert(echo_args.end(), security.begin(), security.end());
    ChildProcess echo(hosts.on(0, echo_args), path(name + "_echo.txt"));
    std::this_thread::sleep_for(300ms);
    auto reader_args =
        cmd({"reader", "--sim", "static", "--sim-duration", "10", "--wait-subscribers", "0"});
    reader_args.insert(reader_args.end(), security.begin(), security.end());
    const auto reader_start = Clock::now();
    ChildProcess reader(hosts.on(1, reader_args), path(name + "_reader.txt"));
    if (const auto first = first_row_after(echo, reader_start, 20s)) {
      std::printf(
          "[ figure ] two hosts, %s: first raw/mag sample %.2f s after the reader started\n",
          name.c_str(), *first);
    }
    EXPECT_EQ(echo.wait_for(25s).value_or(-1), 0) << echo.output() << reader.output();
    EXPECT_EQ(csv_rows(echo.output()), 20u) << echo.output() << reader.output();
    reader.stop();
    std::this_thread::sleep_for(300ms);  // the last packets reach the file before it stops
    capture.stop(5s, SIGINT);
    return ecompass::test::read_text(pcap);
  };

  // Control: unsecured, the capture shows the topic name (discovery) and the key (data) in clear.
  const std::string plain = exchange("plain", false);
  EXPECT_GT(count_occurrences(plain, "ecompass/raw/mag"),
            count_occurrences(plain, "<topic>ecompass/raw/mag</topic>"));
  EXPECT_TRUE(contains(plain, "imu0"));

  const std::string secured = exchange("secured", true);
  EXPECT_TRUE(contains(secured, "RTPS")) << "the capture saw no DDS traffic";
  // The topic name appears only inside the permissions documents that the authentication
  // handshake carries in clear by the DDS Security standard (property c.perm), never in
  // discovery or data: every occurrence is a <topic> element of a permissions XML.
  EXPECT_EQ(count_occurrences(secured, "ecompass/raw/mag"),
            count_occurrences(secured, "<topic>ecompass/raw/mag</topic>"))
      << "topic name in clear outside the permissions documents";
  std::printf(
      "[ figure ] secured capture: topic name %zu times, each inside a permissions document\n",
      count_occurrences(secured, "ecompass/raw/mag"));
  EXPECT_FALSE(contains(secured, "ecompass::MagSample")) << "type name in clear";
  EXPECT_FALSE(contains(secured, "imu0")) << "sample key in clear";
  std::printf(
      "[ figure ] capture: %zu bytes unsecured, %zu bytes secured (same 20-sample exchange)\n",
      plain.size(), secured.size());
}

}  // namespace
