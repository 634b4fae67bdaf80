// Separate machines on a LAN that drops multicast, and faults on the link (issue 13). Each host is
// a network namespace on a private bridge (tests/support/host_network.hpp): reader, calibrator,
// fusion and a heading subscriber on four hosts, a Fast DDS Discovery Server (`fastdds
// discovery`, Debian's fastdds-tools) on a fifth. Everything runs through the real `ecompass`
// command with the client settings deploy/ documents. Times (discovery, recovery) are printed as
// figures; pass/fail asserts behaviour with generous bounds.
#include <gtest/gtest.h>

#include <algorithm>
#include <csignal>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "ecompass.h"
#include "heading_log.hpp"
#include "host_network.hpp"
#include "process.hpp"

namespace {
using ecompass::test::ChildProcess;
using ecompass::test::eventually;
using ecompass::test::HeadingLog;
using ecompass::test::HeadingRow;
using ecompass::test::HostNetwork;
using ecompass::test::read_text;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

constexpr int kReaderHost = 0, kCalibratorHost = 1, kFusionHost = 2, kSubscriberHost = 3,
              kServerHost = 4;
constexpr int kHosts = 5;
constexpr int kServerPort = 11811;

double seconds_between(Clock::time_point from, Clock::time_point to) {
  return std::chrono::duration<double>(to - from).count();
}

bool calibrated(const HeadingRow& r) {
  return (r.flags & ecompass::HEADING_FLAG_UNCALIBRATED) == 0;
}
bool stale(const HeadingRow& r) {
  return (r.flags & ecompass::HEADING_FLAG_STALE_INPUT) != 0;
}

// The pid of `parent`'s first child: `fastdds discovery` is a Python wrapper that runs
// /usr/bin/fast-discovery-server as its child; killing the server means killing that one.
pid_t first_child(pid_t parent) {
  const std::string children = read_text("/proc/" + std::to_string(parent) + "/task/" +
                                         std::to_string(parent) + "/children");
  return static_cast<pid_t>(std::strtol(children.c_str(), nullptr, 10));
}

// How components on the LAN discover each other.
enum class Discovery {
  kMulticast,     // Fast DDS's default (SPDP over multicast)
  kServerEnv,     // env ROS_DISCOVERY_SERVER=IP:PORT
  kServerProfile  // --participant-profile ecompass.participant.discovery_client, edited address
};

class SeparateHosts : public ecompass::test::ProcessTest {
 protected:
  void SetUp() override {
    std::string why_not;
    if (!HostNetwork::nftables_available(why_not)) GTEST_SKIP() << "separate hosts: " << why_not;
    if (!ecompass::test::have_program("fastdds")) {
      GTEST_SKIP() << "the Discovery Server tool fastdds (Debian package fastdds-tools) is missing";
    }
    lan_ = std::make_unique<HostNetwork>(kHosts);
    ASSERT_TRUE(lan_->ok()) << lan_->error();
  }

  std::string server_address() const {
    return lan_->address(kServerHost) + ":" + std::to_string(kServerPort);
  }

  // The deploy/ profiles with the Discovery Server's address filled in, as the walk-through
  // tells a user to do (deploy/README.md): the one address of the client profile replaced.
  std::string client_profiles() {
    const std::string file = path("ecompass_profiles.xml");
    std::string xml =
        read_text(std::string(ECOMPASS_SOURCE_DIR) + "/deploy/profiles/ecompass_profiles.xml");
    const std::string placeholder = "<address>192.168.1.10</address>";
    const auto at = xml.find(placeholder);
    EXPECT_NE(at, std::string::npos) << "the client profile's address is not where the "
                                        "walk-through says";
    if (at != std::string::npos) {
      xml.replace(at, placeholder.size(), "<address>" + lan_->address(kServerHost) + "</address>");
    }
    std::ofstream(file) << xml;
    return file;
  }

  // `ecompass ARGS` on `host` with the client settings of `discovery`.
  std::vector<std::string> on(int host, Discovery discovery,
                              std::initializer_list<std::string> args) {
    std::vector<std::string> argv;
    if (discovery == Discovery::kServerEnv) {
      argv.push_back("ROS_DISCOVERY_SERVER=" + server_address());
    }
    const auto command = cmd(args);
    argv.insert(argv.end(), command.begin(), command.end());
    if (discovery == Discovery::kServerProfile) {
      if (profiles_.empty()) profiles_ = client_profiles();
      argv.insert(argv.end(), {"--profiles", profiles_, "--participant-profile",
                               "ecompass.participant.discovery_client"});
    }
    return lan_->on(host, argv);
  }

  // The server as deploy/systemd runs it: a BACKUP server (-b) keeping its discovery database in
  // its working directory, so a restarted one knows the clients at once. (A plain server, seen
  // here: a component restarted on the same host while it was down was never matched after it
  // came back.)
  void start_server(int generation) {
    end_server();
    server_ = std::make_unique<ChildProcess>(
        lan_->on(kServerHost,
                 {"/bin/sh", "-c",
                  "cd '" + dir_ + "' && exec fastdds discovery -i 0 -l " +
                      lan_->address(kServerHost) + " -p " + std::to_string(kServerPort) + " -b"}),
        path("server" + std::to_string(generation) + ".txt"));
  }

  // Ends the server's processes. ChildProcess's destructor kills only the wrapper, and its
  // fast-discovery-server child then ran on (15 left behind by five suite runs here): the server
  // first.
  void end_server() {
    if (!server_) return;
    const pid_t server = first_child(server_->pid());
    if (server > 0) ::kill(server, SIGKILL);
    server_.reset();
  }
  void TearDown() override { end_server(); }

  // Kills the Discovery Server as a crash would (SIGKILL to fast-discovery-server itself).
  void kill_server() {
    ASSERT_TRUE(eventually([&] { return first_child(server_->pid()) > 0; }, 5000ms))
        << "fastdds discovery did not start fast-discovery-server\n"
        << server_->output();
    ::kill(first_child(server_->pid()), SIGKILL);
    EXPECT_TRUE(server_->wait_for(10s).has_value()) << "the wrapper did not end with its server";
  }

  // Reader, calibrator and fusion on their hosts, a heading subscriber on its own.
  void start_pipeline(Discovery discovery) {
    calibrator_ = std::make_unique<ChildProcess>(
        on(kCalibratorHost, discovery, {"calibrator", "--state", path("state.json"), "--reset"}),
        path("calibrator.txt"));
    start_fusion(discovery, 0);
    subscriber_ = std::make_unique<ChildProcess>(
        on(kSubscriberHost, discovery, {"echo", "heading", "--csv"}), path("headings.txt"));
    // Real time (speed 1): stamps follow the wall clock, so "a heading of data after the fault"
    // is a stamp after it.
    reader_ = std::make_unique<ChildProcess>(
        on(kReaderHost, discovery,
           {"reader", "--sim", "tumble", "--sim-duration", "3600", "--wait-subscribers", "0"}),
        path("reader.txt"));
    headings_ = std::make_unique<HeadingLog>(path("headings.txt"));
  }

  void start_fusion(Discovery discovery, int generation) {
    fusion_ = std::make_unique<ChildProcess>(
        on(kFusionHost, discovery,
           {"fusion", "--stale-after", "0.5", "--id", "fusion-" + std::to_string(generation)}),
        path("fusion" + std::to_string(generation) + ".txt"));
  }

  // Everything each component printed, for a failure message.
  std::string outputs() const {
    std::string all;
    for (const auto* p : {&server_, &calibrator_, &fusion_, &reader_, &subscriber_}) {
      if (*p) all += "--- " + (*p)->output_file() + ":\n" + (*p)->output().substr(0, 3000) + "\n";
    }
    return all;
  }

  // Calibrated headings from the fusion reached the subscriber (the whole chain works).
  void expect_calibrated_headings(std::chrono::seconds timeout) {
    const auto since = Clock::now() - 3600s;
    ASSERT_TRUE(eventually([&] { return headings_->count(since, calibrated) >= 100; }, timeout))
        << "calibrated headings at the subscriber: " << headings_->count(since, calibrated) << "\n"
        << outputs();
    EXPECT_NE(headings_->rows().back().producer.find("fusion-"), std::string::npos);
  }

  // Starts one more subscriber on `host` and returns how long it took from its start
  // until it printed a heading (the durable last heading arrives on match: this is the time to
  // discover a running fusion, process start included). Negative when none came in `timeout`.
  double late_joiner_seconds(int host, Discovery discovery, const std::string& name,
                             std::chrono::seconds timeout) {
    const auto started = Clock::now();
    ChildProcess late(on(host, discovery, {"echo", "heading", "--csv"}), path(name));
    HeadingLog log(path(name));
    const auto any = [](const HeadingRow&) { return true; };
    if (!eventually([&] { return log.first(started, any).has_value(); }, timeout)) return -1;
    return seconds_between(started, log.first(started, any)->seen);
  }

  std::unique_ptr<HostNetwork> lan_;
  std::string profiles_;
  std::unique_ptr<ChildProcess> server_, calibrator_, fusion_, reader_, subscriber_;
  std::unique_ptr<HeadingLog> headings_;
};

TEST_F(SeparateHosts, WithMulticastDroppedPlainDiscoveryFindsNothing) {
  // On the plain LAN a late subscriber finds the running pipeline by multicast; once the bridge
  // drops multicast, a new one finds nothing although the running ones keep talking (unicast).
  start_pipeline(Discovery::kMulticast);
  expect_calibrated_headings(90s);
  if (HasFatalFailure()) return;
  const double multicast_s =
      late_joiner_seconds(kSubscriberHost, Discovery::kMulticast, "late0.txt", 30s);
  EXPECT_GT(multicast_s, 0) << "a late subscriber on the plain LAN got no heading\n" << outputs();
  std::printf(
      "[ figures ] discovery by multicast: a late subscriber's first heading %.2f s "
      "after its start\n",
      multicast_s);

  ASSERT_TRUE(lan_->drop_multicast()) << lan_->error();
  const long dropped_before = lan_->multicast_dropped();
  // On a host no participant has talked to: a new participant on a host that had one before may
  // take over its port, to which the others still announce themselves by unicast until its
  // lease (20 s) ends, and so find it without multicast.
  EXPECT_LT(late_joiner_seconds(kServerHost, Discovery::kMulticast, "late1.txt", 10s), 0)
      << "a subscriber found the fusion although the bridge drops multicast";
  EXPECT_GT(lan_->multicast_dropped(), dropped_before)
      << "the rule dropped no multicast: it did not test what it claims";
  // The participants matched before the drop still deliver.
  const auto now = Clock::now();
  EXPECT_TRUE(eventually([&] { return headings_->count(now, calibrated) >= 10; }, 10000ms));
}

class DiscoveryServer : public SeparateHosts, public ::testing::WithParamInterface<Discovery> {};

TEST_P(DiscoveryServer, PipelineOnALanWithoutMulticast) {
  ASSERT_TRUE(lan_->drop_multicast()) << lan_->error();
  start_server(0);
  start_pipeline(GetParam());
  expect_calibrated_headings(90s);
  if (HasFatalFailure()) return;
  EXPECT_GT(lan_->multicast_dropped(), 0) << "nothing sent multicast: the drop tested nothing";
  const double server_s = late_joiner_seconds(kSubscriberHost, GetParam(), "late.txt", 30s);
  EXPECT_GT(server_s, 0) << "a late subscriber got no heading through the server\n" << outputs();
  std::printf(
      "[ figures ] discovery through the Discovery Server (%s): a late subscriber's "
      "first heading %.2f s after its start\n",
      GetParam() == Discovery::kServerEnv ? "ROS_DISCOVERY_SERVER" : "XML client profile",
      server_s);
}

INSTANTIATE_TEST_SUITE_P(ClientSettings, DiscoveryServer,
                         ::testing::Values(Discovery::kServerEnv, Discovery::kServerProfile),
                         [](const auto& param_info) {
                           return param_info.param == Discovery::kServerEnv ? "Environment"
                                                                            : "XmlProfile";
                         });

TEST_F(SeparateHosts, HeadingsResumeWhenTheDiscoveryServerRestarts) {
  // The server dies mid-run (SIGKILL). Matched components keep talking (data goes directly
  // between them); a fusion restarted while the server is down is found once it is back.
  ASSERT_TRUE(lan_->drop_multicast()) << lan_->error();
  start_server(0);
  start_pipeline(Discovery::kServerEnv);
  expect_calibrated_headings(90s);
  if (HasFatalFailure()) return;
  kill_server();
  if (HasFatalFailure()) return;
  const auto server_down = Clock::now();
  EXPECT_TRUE(eventually([&] { return headings_->count(server_down, calibrated) >= 20; }, 10000ms))
      << "matched components stopped talking when the server died\n"
      << outputs();

  fusion_->signal(SIGKILL);
  fusion_->wait_for(5s);
  start_fusion(Discovery::kServerEnv, 1);
  const auto from_new_fusion = [&](const HeadingRow& r) {
    return calibrated(r) && !stale(r) && r.producer == "fusion-1";
  };
  std::this_thread::sleep_for(5s);
  EXPECT_EQ(headings_->count(server_down, from_new_fusion), 0u)
      << "the new fusion was found without the server: the test does not test the server";
  const auto restarted = Clock::now();
  start_server(1);
  ASSERT_TRUE(
      eventually([&] { return headings_->first(restarted, from_new_fusion).has_value(); }, 60000ms))
      << "no heading from the fusion restarted while the server was down\n"
      << outputs();
  std::printf(
      "[ figures ] Discovery Server restarted: the fusion started while it was down "
      "delivered %.2f s after the server's restart\n",
      seconds_between(restarted, headings_->first(restarted, from_new_fusion)->seen));
}

// The seq of the calibration a new subscriber (argv: `echo calibration/mag --samples 1`) got; -1
// when none came.
long durable_calibration_seq(const std::vector<std::string>& argv, const std::string& log) {
  ChildProcess echo(argv, log);
  echo.wait_for(30s);
  std::istringstream in(echo.output());
  std::vector<std::string> header, row;
  auto split = [](const std::string& line) {
    std::vector<std::string> cells;
    std::istringstream s(line);
    for (std::string c; std::getline(s, c, ',');) cells.push_back(c);
    return cells;
  };
  for (std::string line; std::getline(in, line);) {
    if (header.empty() && line.rfind("sensor_id,", 0) == 0) {
      header = split(line);
    } else if (!header.empty() && split(line).size() == header.size()) {
      row = split(line);
    }
  }
  for (std::size_t i = 0; i < row.size(); ++i) {
    if (header[i] == "seq") return std::stol(row[i]);
  }
  return -1;
}

class LinkFaults : public SeparateHosts {
 protected:
  // The calibrator's host is cut off the LAN (its cable pulled at the switch) for `cut`, then
  // plugged in again. Its fusion, still fed by the reader's accelerometer and gyroscope, flags its
  // magnetometer input stale during the cut; after it, headings of new data come without the flag
  // and calibrated, and a new subscriber still gets the calibration at once (TRANSIENT_LOCAL).
  void cut_calibrator_for(std::chrono::seconds cut) {
    start_pipeline(Discovery::kMulticast);
    expect_calibrated_headings(90s);
    if (HasFatalFailure()) return;
    const std::vector<std::string> durable =
        on(kSubscriberHost, Discovery::kMulticast,
           {"echo", "calibration/mag", "--csv", "--samples", "1", "--duration", "20"});
    const long seq_before = durable_calibration_seq(durable, path("calibration0.txt"));
    ASSERT_GE(seq_before, 0) << "no calibration before the cut\n" << outputs();

    const auto cut_at = Clock::now();
    ASSERT_TRUE(lan_->cut_link(kCalibratorHost)) << lan_->error();
    EXPECT_TRUE(eventually([&] { return headings_->count(cut_at, stale) > 0; }, 10000ms))
        << "no stale heading while the calibrator was cut off\n"
        << outputs();
    std::this_thread::sleep_until(cut_at + cut);
    const double restored_wall = ecompass::test::wall_clock_s();
    const auto restored = Clock::now();
    ASSERT_TRUE(lan_->restore_link(kCalibratorHost)) << lan_->error();
    const auto good = [&](const HeadingRow& r) {
      return r.stamp_s > restored_wall && calibrated(r) && !stale(r);
    };
    ASSERT_TRUE(eventually([&] { return headings_->first(restored, good).has_value(); }, 90000ms))
        << "no good heading within 90 s of restoring the link\n"
        << outputs();
    std::printf(
        "[ figures ] calibrator's link cut for %lld s: first good heading %.2f s after "
        "the link came back\n",
        static_cast<long long>(cut.count()),
        seconds_between(restored, headings_->first(restored, good)->seen));
    // The flag is cleared for good: 3 s of headings (at least 20) without it. It may flicker
    // first: the calibrator's backlog arrives in bursts, and a gap over --stale-after between
    // them is (rightly) stale input again.
    Clock::time_point clear_since = restored;
    const auto cleared = [&] {
      for (const auto& r : headings_->rows()) {
        if (r.seen >= restored && stale(r)) clear_since = std::max(clear_since, r.seen);
      }
      return Clock::now() - clear_since >= 3s &&
             headings_->count(clear_since, [](const HeadingRow& r) { return !stale(r); }) >= 20;
    };
    EXPECT_TRUE(eventually(
        [&] {
          headings_->poll();
          return cleared();
        },
        60000ms))
        << "the stale flag did not stay cleared after the cut\n"
        << outputs();
    std::printf(
        "[ figures ] calibrator's link cut for %lld s: last stale heading %.2f s after "
        "the link came back\n",
        static_cast<long long>(cut.count()), seconds_between(restored, clear_since));
    // The calibrator may have refined its fit since (a higher seq), never lost it.
    EXPECT_GE(durable_calibration_seq(durable, path("calibration1.txt")), seq_before)
        << "no calibration (or an older one) for a new subscriber after the cut\n"
        << outputs();
  }
};

TEST_F(LinkFaults, HeadingsResumeAfterAFiveSecondCut) {
  cut_calibrator_for(5s);
}

// Longer than the participant lease (20 s): both sides forget each other and rediscover.
TEST_F(LinkFaults, HeadingsResumeAfterASixtySecondCut) {
  cut_calibrator_for(60s);
}

// The client profile is chosen by name through the normal configuration path; a name the
// profiles do not have is refused before any DDS traffic, naming it (not a silent fallback to
// multicast discovery on a network without it).
class ParticipantProfile : public ecompass::test::ProcessTest {};

TEST_F(ParticipantProfile, AProfileTheFileLacksIsRefusedByNameFromFlagAndConfig) {
  const auto flag = ecompass::test::run_ecompass(
      {"echo", "heading", "--duration", "1", "--participant-profile", "ecompass.participant.nope"},
      dir_);
  EXPECT_EQ(flag.status, 1) << flag.output;
  EXPECT_TRUE(flag.printed("participant profile 'ecompass.participant.nope' not found"))
      << flag.output;
  std::ofstream(path("echo.yaml")) << "participant-profile: ecompass.participant.nope\n";
  const auto config = ecompass::test::run_ecompass(
      {"echo", "heading", "--duration", "1", "--config", path("echo.yaml")}, dir_);
  EXPECT_EQ(config.status, 1) << config.output;
  EXPECT_TRUE(config.printed("participant profile 'ecompass.participant.nope' not found"))
      << config.output;
  // The deploy/ client profile itself is there (with the placeholder address).
  const auto client =
      ecompass::test::run_ecompass({"echo", "heading", "--duration", "1", "--participant-profile",
                                    "ecompass.participant.discovery_client"},
                                   dir_);
  EXPECT_EQ(client.status, 0) << client.output;
}

}  // namespace
