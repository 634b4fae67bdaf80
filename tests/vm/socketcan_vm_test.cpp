// socketcan_vm_test: the transport's SocketCAN code against the real kernel stack (vcan), with
// can-utils (cansend, canplayer) as an independent frame source.
//
// Usage (inside the VM harness, as root, with vcan0 = CAN FD capable MTU 72 and vcan1 = classic
// MTU 16 up; see tests/vm/run_in_vm.sh):
//   build/bin/socketcan_vm_test [--gtest_filter=...]
//   env ECOMPASS_VCAN_FD=vcan0 ECOMPASS_VCAN_CLASSIC=vcan1 (defaults), ECOMPASS_CAN_UTILS=/usr/bin
// On a kernel without AF_CAN (this project's build host) every test skips, saying why.
// The interface down/up test toggles IFF_UP of vcan0 by ioctl (needs CAP_NET_ADMIN) and restores
// it. A vcan cannot produce real bus errors: the error-frame test INJECTS error frames by sending
// frames with CAN_ERR_FLAG through a raw socket, which vcan echoes to every error-mask receiver.
// No pass/fail depends on timing: waits are bounded and generous.
#include <gtest/gtest.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "ecompass/transport/bus_state.hpp"
#include "ecompass/transport/can_filter.hpp"
#include "ecompass/transport/candump.hpp"
#include "ecompass/transport/dbc.hpp"
#include "ecompass/transport/mapping.hpp"
#include "ecompass/transport/sample_decoder.hpp"
#include "ecompass/transport/socketcan.hpp"
#include "process.hpp"

using namespace ecompass::transport;
using namespace std::chrono_literals;

namespace {

std::string env_or(const char* name, const char* fallback) {
  const char* v = std::getenv(name);
  return v && *v ? v : fallback;
}
const std::string kFdIf = env_or("ECOMPASS_VCAN_FD", "vcan0");
const std::string kClassicIf = env_or("ECOMPASS_VCAN_CLASSIC", "vcan1");
const std::string kCanUtils = env_or("ECOMPASS_CAN_UTILS", "/usr/bin");

std::int64_t realtime_ns() {
  timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// Why SocketCAN tests cannot run here, or empty.
std::string missing_capability() {
  FileDescriptor fd;
  int err = 0;
  if (auto e = socketcan::open_raw(fd, &err); !e.empty())
    return "no SocketCAN in this kernel (" + e + "); these tests run inside tests/vm/run_in_vm.sh";
  int index = 0;
  for (const auto& name : {kFdIf, kClassicIf})
    if (auto e = socketcan::interface_index(fd.get(), name, index); !e.empty())
      return "interface missing (" + e + "); the VM harness creates vcan0 (FD) and vcan1";
  return {};
}

#define REQUIRE_SOCKETCAN()                              \
  do {                                                   \
    static const std::string why = missing_capability(); \
    if (!why.empty()) GTEST_SKIP() << why;               \
  } while (0)

// Sets or clears IFF_UP of an interface by ioctl (as `ip link set dev X up/down`).
std::string set_interface_up(const std::string& name, bool up) {
  FileDescriptor fd;
  if (auto e = socketcan::open_raw(fd); !e.empty()) return e;
  ifreq ifr{};
  std::strncpy(ifr.ifr_name, name.c_str(), IFNAMSIZ - 1);
  if (ioctl(fd.get(), SIOCGIFFLAGS, &ifr) < 0)
    return std::string("SIOCGIFFLAGS: ") + std::strerror(errno);
  if (up) {
    ifr.ifr_flags = static_cast<short>(ifr.ifr_flags | IFF_UP);
  } else {
    ifr.ifr_flags = static_cast<short>(ifr.ifr_flags & ~IFF_UP);
  }
  if (ioctl(fd.get(), SIOCSIFFLAGS, &ifr) < 0)
    return std::string("SIOCSIFFLAGS: ") + std::strerror(errno);
  return {};
}

SocketCanReceiver open_receiver(ReceiverOptions o) {
  std::string err;
  auto rx = SocketCanReceiver::open(o);
  err = rx.error();
  if (!rx) throw std::runtime_error("cannot open receiver on " + o.interface + ": " + err);
  return std::move(*rx);
}

SocketCanSender open_sender(SenderOptions o) {
  std::string err;
  auto tx = SocketCanSender::open(o);
  err = tx.error();
  if (!tx) throw std::runtime_error("cannot open sender on " + o.interface + ": " + err);
  return std::move(*tx);
}

// Receives until `count` frames arrived or `limit` passed.
std::vector<CanFrame> receive_frames(SocketCanReceiver& rx, std::size_t count,
                                     std::chrono::milliseconds limit = 5000ms,
                                     std::vector<BusEvent>* events_out = nullptr) {
  std::vector<CanFrame> frames;
  std::vector<BusEvent> events;
  const auto deadline = std::chrono::steady_clock::now() + limit;
  while (frames.size() < count && std::chrono::steady_clock::now() < deadline) {
    rx.receive(frames, events, 100ms);
  }
  if (events_out) *events_out = events;
  return frames;
}

int run_tool(const std::vector<std::string>& argv) {
  ecompass::test::ChildProcess p(argv);
  auto rc = p.wait_for(10s);
  return rc ? *rc : -1;
}

CanFrame classic(std::uint32_t id, std::vector<std::uint8_t> data, bool extended = false) {
  CanFrame f;
  f.id = id;
  f.extended = extended;
  f.len = static_cast<std::uint8_t>(data.size());
  std::copy(data.begin(), data.end(), f.data.begin());
  return f;
}

}  // namespace

TEST(SocketCanVm, ReceivesFramesSentByCansend) {
  REQUIRE_SOCKETCAN();
  ReceiverOptions o;
  o.interface = kFdIf;
  auto rx = open_receiver(o);
  ASSERT_EQ(run_tool({kCanUtils + "/cansend", kFdIf, "123#DEADBEEF"}), 0);
  ASSERT_EQ(run_tool({kCanUtils + "/cansend", kFdIf, "12345678#0011223344556677"}), 0);
  ASSERT_EQ(run_tool({kCanUtils + "/cansend", kFdIf, "456#R"}), 0);
  auto frames = receive_frames(rx, 3);
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(format_candump_frame(frames[0]), "123#DEADBEEF");
  EXPECT_FALSE(frames[0].extended);
  EXPECT_EQ(format_candump_frame(frames[1]), "12345678#0011223344556677");
  EXPECT_TRUE(frames[1].extended);
  EXPECT_TRUE(frames[2].remote);
  EXPECT_EQ(frames[2].id, 0x456u);
  EXPECT_FALSE(frames[0].fd);
}

TEST(SocketCanVm, ReceivesACanplayerReplayOfOurOwnLogFormat) {
  REQUIRE_SOCKETCAN();
  // A log written by CandumpWriter, replayed by can-utils' canplayer: both directions of the
  // format's interoperability in one test.
  const std::string dir = ecompass::test::make_temp_dir("vm_canplayer");
  const std::string path = dir + "/replay.log";
  std::vector<CanFrame> written;
  {
    std::ofstream out(path);
    CandumpWriter w(out);
    for (int i = 0; i < 40; ++i) {
      CanFrame f = classic(0x100u + static_cast<unsigned>(i % 7),
                           {static_cast<std::uint8_t>(i), 0xA5, static_cast<std::uint8_t>(255 - i)},
                           i % 5 == 0);
      if (i % 9 == 0) {  // some FD frames
        f.fd = true;
        f.brs = true;
        f.len = 12;
        for (int k = 0; k < 12; ++k)
          f.data[static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(i + k);
      }
      f.stamp_ns = 1'700'000'000'000'000'000 + i * 1'000'000LL;
      written.push_back(f);
      w.write(f, kFdIf);
    }
  }
  ReceiverOptions o;
  o.interface = kFdIf;
  auto rx = open_receiver(o);
  // -t: ignore the timestamps (send at once); -I: input file.
  ASSERT_EQ(run_tool({kCanUtils + "/canplayer", "-t", "-I", path}), 0);
  auto frames = receive_frames(rx, written.size());
  ASSERT_EQ(frames.size(), written.size());
  for (std::size_t i = 0; i < frames.size(); ++i) {
    CanFrame expect = written[i];
    expect.stamp_ns = frames[i].stamp_ns;
    EXPECT_EQ(format_candump_frame(frames[i]), format_candump_frame(expect)) << "frame " << i;
    EXPECT_EQ(frames[i].fd, expect.fd) << "frame " << i;
  }
}

TEST(SocketCanVm, KernelFiltersMatchTheParsedCandumpSyntax) {
  REQUIRE_SOCKETCAN();
  // Each filter string is applied by the kernel; the set of ids that arrive must equal what the
  // pure model (CanFilterSet::accepts) predicts for the same frames.
  const std::vector<std::string> filter_texts = {"110:7F0",           "123~7FF",
                                                 "110:7F0,200:700",   "12345678:1FFFFFFF",
                                                 "100:700,1F0~7F0,j", "00000110:800007FF"};
  std::vector<CanFrame> probes = {classic(0x110, {1}),
                                  classic(0x11F, {2}),
                                  classic(0x120, {3}),
                                  classic(0x123, {4}),
                                  classic(0x200, {5}),
                                  classic(0x2FF, {6}),
                                  classic(0x1F5, {7}),
                                  classic(0x110, {8}, true),
                                  classic(0x12345678, {9}, true),
                                  classic(0x12345679, {10}, true)};
  auto tx = open_sender(SenderOptions{kFdIf});
  for (const auto& text : filter_texts) {
    auto parsed = parse_can_filters(text);
    ASSERT_TRUE(parsed) << parsed.error();
    ReceiverOptions o;
    o.interface = kFdIf;
    o.filters = *parsed;
    auto rx = open_receiver(o);
    std::multiset<int> expected;
    for (const auto& p : probes) {
      const std::uint32_t raw = p.id | (p.extended ? CAN_EFF_FLAG : 0u);
      if (parsed->accepts(raw)) expected.insert(p.data[0]);
      ASSERT_EQ(tx.send(p).status, SendStatus::kOk);
    }
    // A final marker frame every filter set lets through would be circular; instead wait for the
    // expected count, then make sure nothing more arrives within a short grace period.
    auto frames = receive_frames(rx, expected.size(), 3000ms);
    std::vector<CanFrame> more;
    std::vector<BusEvent> ev;
    rx.receive(more, ev, 200ms);
    std::multiset<int> got;
    for (const auto& f : frames) got.insert(f.data[0]);
    for (const auto& f : more) got.insert(f.data[0]);
    EXPECT_EQ(got, expected) << "filter " << text;
  }
}

TEST(SocketCanVm, FdFramesTravelAndAClassicInterfaceRefusesThem) {
  REQUIRE_SOCKETCAN();
  ReceiverOptions o;
  o.interface = kFdIf;
  auto rx = open_receiver(o);
  EXPECT_TRUE(rx.fd_capable());
  SenderOptions so;
  so.interface = kFdIf;
  so.fd_frames = true;
  auto tx = open_sender(so);
  CanFrame f;
  f.id = 0x18FEC110;
  f.extended = true;
  f.fd = true;
  f.brs = true;
  f.len = 64;
  for (int i = 0; i < 64; ++i)
    f.data[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(i * 3);
  ASSERT_EQ(tx.send(f).status, SendStatus::kOk);
  CanFrame g = classic(0x1A0, {});
  g.fd = true;
  g.len = 12;
  g.data[11] = 0x77;
  ASSERT_EQ(tx.send(g).status, SendStatus::kOk);
  // cansend as the independent FD source.
  ASSERT_EQ(run_tool({kCanUtils + "/cansend", kFdIf, "321##2112233445566778899AABBCC"}), 0);
  auto frames = receive_frames(rx, 3);
  ASSERT_EQ(frames.size(), 3u);
  f.stamp_ns = frames[0].stamp_ns;
  EXPECT_EQ(frames[0], f);
  EXPECT_TRUE(frames[1].fd);
  EXPECT_EQ(frames[1].len, 12);
  EXPECT_EQ(frames[1].data[11], 0x77);
  EXPECT_EQ(frames[2].len, 12);
  EXPECT_TRUE(frames[2].esi);
  EXPECT_FALSE(frames[2].brs);

  so.interface = kClassicIf;
  std::string err;
  err = SocketCanSender::open(so).error();
  EXPECT_FALSE(err.empty()) << "opened where it should fail";
  EXPECT_NE(err.find("not CAN FD capable"), std::string::npos) << err;
  ReceiverOptions oc;
  oc.interface = kClassicIf;
  auto rxc = open_receiver(oc);
  EXPECT_FALSE(rxc.fd_capable());
}

TEST(SocketCanVm, KernelTimestampsAreMonotonicAndCloseToTheWallClock) {
  REQUIRE_SOCKETCAN();
  ReceiverOptions o;
  o.interface = kFdIf;
  auto rx = open_receiver(o);
  auto tx = open_sender(SenderOptions{kFdIf});
  const std::int64_t before = realtime_ns();
  for (int i = 0; i < 20; ++i) {
    ASSERT_EQ(tx.send(classic(0x300, {static_cast<std::uint8_t>(i)})).status, SendStatus::kOk);
    std::this_thread::sleep_for(1ms);
  }
  auto frames = receive_frames(rx, 20);
  const std::int64_t after = realtime_ns();
  ASSERT_EQ(frames.size(), 20u);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    EXPECT_GE(frames[i].stamp_ns, before - 1'000'000'000) << i;
    EXPECT_LE(frames[i].stamp_ns, after + 1'000'000) << i;
    if (i > 0) {
      EXPECT_GE(frames[i].stamp_ns, frames[i - 1].stamp_ns) << i;
    }
  }
  // Sent 1 ms apart: the stamps must be distinct (real kernel stamps, not one read-time stamp).
  EXPECT_GT(frames.back().stamp_ns, frames.front().stamp_ns);
  EXPECT_EQ(rx.stats().missing_timestamps, 0u);
}

TEST(SocketCanVm, InjectedErrorFramesBecomeBusStateEvents) {
  REQUIRE_SOCKETCAN();
  // NOTE: a vcan has no controller and never produces bus errors by itself. These error frames
  // are INJECTED: sent through a CAN_RAW socket with CAN_ERR_FLAG set; vcan echoes them to every
  // socket whose CAN_RAW_ERR_FILTER matches, exactly where a real controller's would arrive.
  ReceiverOptions o;
  o.interface = kFdIf;
  o.error_mask = CAN_ERR_MASK;
  auto rx = open_receiver(o);
  ReceiverOptions quiet;
  quiet.interface = kFdIf;
  quiet.error_mask = 0;
  auto rx_no_errors = open_receiver(quiet);
  auto tx = open_sender(SenderOptions{kFdIf});

  CanFrame passive =
      classic(CAN_ERR_CRTL | CAN_ERR_CNT, {0, CAN_ERR_CRTL_TX_PASSIVE, 0, 0, 0, 0, 130, 5});
  passive.error = true;
  CanFrame busoff = classic(CAN_ERR_BUSOFF, {0, 0, 0, 0, 0, 0, 0, 0});
  busoff.error = true;
  CanFrame restarted = classic(CAN_ERR_RESTARTED, {0, 0, 0, 0, 0, 0, 0, 0});
  restarted.error = true;

  std::vector<CanFrame> frames;
  std::vector<BusEvent> events;
  auto wait_event = [&](BusEventKind kind) {
    const auto deadline = std::chrono::steady_clock::now() + 3s;
    while (std::chrono::steady_clock::now() < deadline) {
      for (const auto& e : events)
        if (e.kind == kind) return true;
      rx.receive(frames, events, 100ms);
    }
    return false;
  };
  ASSERT_EQ(tx.send(passive).status, SendStatus::kOk);
  ASSERT_TRUE(wait_event(BusEventKind::kErrorPassive));
  EXPECT_EQ(rx.bus_state(), BusState::kErrorPassive);
  for (const auto& e : events) {
    if (e.kind != BusEventKind::kErrorPassive) continue;
    EXPECT_EQ(e.tx_errors, 130);
    EXPECT_EQ(e.rx_errors, 5);
    EXPECT_GT(e.stamp_ns, 0);
  }
  ASSERT_EQ(tx.send(busoff).status, SendStatus::kOk);
  ASSERT_TRUE(wait_event(BusEventKind::kBusOff));
  EXPECT_EQ(rx.bus_state(), BusState::kBusOff);
  ASSERT_EQ(tx.send(restarted).status, SendStatus::kOk);
  ASSERT_TRUE(wait_event(BusEventKind::kRestarted));
  EXPECT_EQ(rx.bus_state(), BusState::kErrorActive);
  EXPECT_TRUE(frames.empty()) << "error frames must not appear as data frames";
  EXPECT_EQ(rx.stats().error_frames, 3u);

  // A receiver without an error mask sees none of them (a data frame marks the end).
  ASSERT_EQ(tx.send(classic(0x42, {1})).status, SendStatus::kOk);
  std::vector<BusEvent> quiet_events;
  auto quiet_frames = receive_frames(rx_no_errors, 1, 3000ms, &quiet_events);
  EXPECT_EQ(quiet_frames.size(), 1u);
  EXPECT_TRUE(quiet_events.empty());
}

TEST(SocketCanVm, ReconnectsWhenTheInterfaceGoesDownAndComesBack) {
  REQUIRE_SOCKETCAN();
  ReceiverOptions o;
  o.interface = kFdIf;
  o.reconnect_poll = 20ms;
  auto rx = open_receiver(o);
  struct Restore {
    ~Restore() { set_interface_up(kFdIf, true); }
  } restore;
  ASSERT_EQ(set_interface_up(kFdIf, false), "");
  std::vector<CanFrame> frames;
  std::vector<BusEvent> events;
  ReceiveResult r = rx.receive(frames, events, 2s);
  EXPECT_EQ(r.status, ReceiveStatus::kInterfaceDown) << to_string(r.status) << " " << r.error;
  ASSERT_FALSE(events.empty());
  EXPECT_EQ(events.back().kind, BusEventKind::kInterfaceDown);
  EXPECT_EQ(rx.bus_state(), BusState::kInterfaceDown);
  // Still down: a further call reports down again at its deadline, not a timeout.
  events.clear();
  r = rx.receive(frames, events, 200ms);
  EXPECT_EQ(r.status, ReceiveStatus::kInterfaceDown);
  EXPECT_FALSE(rx.connected());

  ASSERT_EQ(set_interface_up(kFdIf, true), "");
  events.clear();
  r = rx.receive(frames, events, 2s);
  EXPECT_EQ(r.status, ReceiveStatus::kOk) << to_string(r.status) << " " << r.error;
  ASSERT_FALSE(events.empty());
  EXPECT_EQ(events.front().kind, BusEventKind::kInterfaceUp);
  EXPECT_TRUE(rx.connected());
  EXPECT_EQ(rx.stats().reconnects, 1u);
  // And frames flow again, from can-utils.
  ASSERT_EQ(run_tool({kCanUtils + "/cansend", kFdIf, "0AB#0102"}), 0);
  auto after = receive_frames(rx, 1);
  ASSERT_EQ(after.size(), 1u);
  EXPECT_EQ(format_candump_frame(after[0]), "0AB#0102");
}

TEST(SocketCanVm, TimeoutOnAnIdleBusIsNotAFailure) {
  REQUIRE_SOCKETCAN();
  ReceiverOptions o;
  o.interface = kClassicIf;
  auto rx = open_receiver(o);
  std::vector<CanFrame> frames;
  std::vector<BusEvent> events;
  const ReceiveResult r = rx.receive(frames, events, 150ms);
  EXPECT_EQ(r.status, ReceiveStatus::kTimeout);
  EXPECT_TRUE(r.error.empty());
  EXPECT_TRUE(frames.empty());
  EXPECT_TRUE(rx.connected());
  // An interface that does not exist is a failure at open, naming it.
  o.interface = "vcan_nope";
  std::string err;
  err = SocketCanReceiver::open(o).error();
  EXPECT_FALSE(err.empty()) << "opened where it should fail";
  EXPECT_NE(err.find("vcan_nope"), std::string::npos) << err;
}

TEST(SocketCanVm, BatchedReadsKeepOrderAndLoseNothing) {
  REQUIRE_SOCKETCAN();
  ReceiverOptions o;
  o.interface = kClassicIf;
  o.batch = 64;
  o.receive_buffer_bytes = 1 << 20;
  auto rx = open_receiver(o);
  auto tx = open_sender(SenderOptions{kClassicIf});
  constexpr int kCount = 500;
  for (int i = 0; i < kCount; ++i) {
    CanFrame f =
        classic(0x555, {static_cast<std::uint8_t>(i & 0xFF), static_cast<std::uint8_t>(i >> 8)});
    ASSERT_EQ(tx.send(f, 1s).status, SendStatus::kOk) << i;
  }
  auto frames = receive_frames(rx, kCount);
  ASSERT_EQ(frames.size(), static_cast<std::size_t>(kCount));
  for (int i = 0; i < kCount; ++i)
    EXPECT_EQ(frames[static_cast<std::size_t>(i)].data[0] |
                  (frames[static_cast<std::size_t>(i)].data[1] << 8),
              i);
  EXPECT_LT(rx.stats().reads, static_cast<std::uint64_t>(kCount))
      << "recvmmsg returned one frame per call";
  EXPECT_EQ(rx.stats().kernel_drops, 0u);
}

TEST(SocketCanVm, ReferenceModuleFramesDecodeAfterTheRealSocket) {
  REQUIRE_SOCKETCAN();
  const std::string dir = std::string(ECOMPASS_SOURCE_DIR) + "/deploy/can/";
  auto dbc = load_dbc(dir + "ecompass_module_fd.dbc");
  ASSERT_TRUE(dbc) << dbc.error();
  auto map = load_mapping(dir + "ecompass_module_fd.yaml");
  ASSERT_TRUE(map) << map.error();
  auto enc = SampleEncoder::create(*dbc, *map);
  auto dec = SampleDecoder::create(*dbc, *map);
  ASSERT_TRUE(enc && dec) << enc.error() << dec.error();
  ReceiverOptions o;
  o.interface = kFdIf;
  auto rx = open_receiver(o);
  SenderOptions so;
  so.interface = kFdIf;
  so.fd_frames = true;
  auto tx = open_sender(so);
  BodyValues v;
  v.mag = Eigen::Vector3d(21.3, -1.5, 43.2);
  v.accel = Eigen::Vector3d(0.1, -0.2, -9.81);
  v.gyro = Eigen::Vector3d(0.01, 0.02, -0.03);
  for (int i = 0; i < 10; ++i)
    ASSERT_EQ(tx.send(enc->encode("ECOMPASS_IMU_FD", v, 0)).status, SendStatus::kOk);
  auto frames = receive_frames(rx, 10);
  ASSERT_EQ(frames.size(), 10u);
  std::vector<SensorSample> samples;
  for (const auto& f : frames) EXPECT_EQ(dec->decode(f, samples), FrameVerdict::kDecoded);
  ASSERT_EQ(samples.size(), 30u);
  for (const auto& s : samples) {
    const Eigen::Vector3d& want = s.kind == SensorKind::kMag     ? *v.mag
                                  : s.kind == SensorKind::kAccel ? *v.accel
                                                                 : *v.gyro;
    EXPECT_LT((s.value - want).norm(), 0.05) << to_string(s.kind);
    EXPECT_GT(s.stamp_ns, 0);
  }
  EXPECT_EQ(dec->counters().rejected(), 0u);
}

TEST(SocketCanVm, ReconnectsWhenTheInterfaceIsDeletedAndCreatedAgain) {
  REQUIRE_SOCKETCAN();
  // ENODEV path: the interface disappears (new ifindex when it is back), so the receiver must
  // reopen by name, not merely wait for IFF_UP. Uses iproute2's ip to create a private vcan.
  std::string ip;
  for (const char* p : {"/usr/sbin/ip", "/sbin/ip", "/usr/bin/ip", "/bin/ip"})
    if (access(p, X_OK) == 0) {
      ip = p;
      break;
    }
  if (ip.empty()) GTEST_SKIP() << "iproute2's ip not found";
  const std::string name = "vcanrc";
  run_tool({ip, "link", "del", "dev", name});  // left over from an earlier run: ignore the result
  ASSERT_EQ(run_tool({ip, "link", "add", "dev", name, "type", "vcan"}), 0);
  struct Remove {
    std::string ip, name;
    ~Remove() { run_tool({ip, "link", "del", "dev", name}); }
  } remove{ip, name};
  ASSERT_EQ(run_tool({ip, "link", "set", "dev", name, "up"}), 0);
  ReceiverOptions o;
  o.interface = name;
  o.reconnect_poll = 20ms;
  auto rx = open_receiver(o);
  ASSERT_EQ(run_tool({ip, "link", "del", "dev", name}), 0);
  std::vector<CanFrame> frames;
  std::vector<BusEvent> events;
  ReceiveResult r = rx.receive(frames, events, 2s);
  EXPECT_EQ(r.status, ReceiveStatus::kInterfaceDown) << to_string(r.status) << " " << r.error;
  EXPECT_FALSE(rx.connected());
  ASSERT_EQ(run_tool({ip, "link", "add", "dev", name, "type", "vcan"}), 0);
  ASSERT_EQ(run_tool({ip, "link", "set", "dev", name, "up"}), 0);
  events.clear();
  r = rx.receive(frames, events, 2s);
  EXPECT_EQ(r.status, ReceiveStatus::kOk) << to_string(r.status) << " " << r.error;
  ASSERT_FALSE(events.empty());
  EXPECT_EQ(events.front().kind, BusEventKind::kInterfaceUp);
  ASSERT_EQ(run_tool({kCanUtils + "/cansend", name, "1CD#AA"}), 0);
  auto after = receive_frames(rx, 1);
  ASSERT_EQ(after.size(), 1u);
  EXPECT_EQ(format_candump_frame(after[0]), "1CD#AA");
}
