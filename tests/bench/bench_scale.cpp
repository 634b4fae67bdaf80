// bench_scale: N sensor modules at 200 Hz (env BENCH_RATE_HZ) on one domain through one `ecompass
// calibrator` and one `ecompass fusion` (every module), for N = 1, 4, 16, 64: samples lost, CPU per
// process, heading latency p50/p99, printed as a table. Not a CI test (./run bench).
//   bench_scale [SECONDS_PER_N=20]     env BENCH_N=16: that N only
//                                      env BENCH_RESTRICTED=1: also a fusion --sensor-id m0
//                                      beside the others (what a restricted process pays)
// The modules: one `modules` child process of this program writes, every 5 ms, each module's
// magnetometer, accelerometer and gyroscope sample (a still, level module, heading different per
// module) on the raw topics with the reader's QoS, stamped with the due time as the reader's
// simulator stamps a frame: what one reader serving N modules on a bus (a `modules:` mapping)
// publishes. The bench writes them itself so that the figures are the calibrator's and the
// fusion's, not a simulated bus's.
// Loss: samples the modules wrote (counted after every reader of the raw topics matched, so that
// discovery is not counted as loss) minus samples the fusion took in (its status counters
// gyro_in, accel_in, mag_in after the run) and the calibrator's mag_in and accel_in. Latency:
// heading arrival at this process minus its stamp (the newest sample's due time), every module.
// Where a shortfall comes from: w_failed counts the modules' write() calls Fast DDS refused (a
// writer's instance or history limit), udp_drop the datagrams the kernel dropped in this network
// namespace because a socket's receive buffer was full (/proc/net/snmp RcvbufErrors; run it in
// a namespace of its own, tests/support/in_private_netns.sh, to count only its own traffic).
// load1: the machine's load average at the end of that N (the machine is shared).
// DDS stays on 127.0.0.1 (ECOMPASS_LOOPBACK=1 is forced).
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "child_process.hpp"
#include "ecompass.h"
#include "ecompass/dds/participant.hpp"
#include "ecompass/dds/subscription.hpp"
#include "ecompass/dds/time.hpp"

namespace {
using Clock = std::chrono::steady_clock;
using namespace ecompass;
using ecompass::cli::ChildProcess;

volatile sig_atomic_t g_stop = 0;
void on_signal(int) {
  g_stop = 1;
}

// Per module: 200 Hz (the figure); env BENCH_RATE_HZ another (e.g. 50: 64 modules then
// carry the samples 16 carry at 200 Hz, so the cost per module up to 64 fits on 2 cores).
double rate_hz() {
  const char* env = std::getenv("BENCH_RATE_HZ");
  return env != nullptr ? std::atof(env) : 200.0;
}
const double kRateHz = rate_hz();

ecompass::dds::ParticipantConfig cfg(const char* name) {
  ecompass::dds::ParticipantConfig c;
  c.name = name;
  c.loopback_only = true;
  return ecompass::dds::with_environment(c);
}

// UDP datagrams this network namespace dropped because a socket's receive buffer was full
// (/proc/net/snmp Udp RcvbufErrors): a dropped DDS sample is only repaired after the writer's
// next heartbeat.
long long udp_receive_buffer_drops() {
  std::ifstream snmp("/proc/net/snmp");
  std::vector<std::string> names;
  for (std::string line; std::getline(snmp, line);) {
    if (line.rfind("Udp: ", 0) != 0) continue;
    std::istringstream in(line.substr(5));
    std::vector<std::string> cells;
    for (std::string c; in >> c;) cells.push_back(c);
    if (names.empty()) {
      names = cells;
      continue;
    }
    for (std::size_t i = 0; i < names.size() && i < cells.size(); ++i)
      if (names[i] == "RcvbufErrors") return std::stoll(cells[i]);
  }
  return -1;
}

double cpu_seconds(pid_t pid) {
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  std::getline(stat, line);
  const auto rp = line.rfind(')');
  if (rp == std::string::npos) return std::numeric_limits<double>::quiet_NaN();
  std::istringstream in(line.substr(rp + 2));
  std::vector<std::string> f;
  for (std::string x; in >> x;) f.push_back(x);
  if (f.size() <= 13) return std::numeric_limits<double>::quiet_NaN();
  return (std::stod(f[11]) + std::stod(f[12])) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

// --- the modules process ---
int run_modules(int n, double seconds, bool restricted) {
  ecompass::dds::Participant p(cfg("bench_modules"));
  auto writer = [&](auto spec) {
    return &p.create_writer(p.topic<typename decltype(spec)::PubSub>(spec.name),
                            p.writer_qos(spec.writer_profile));
  };
  auto* mag_w = writer(ecompass::dds::specs::kRawMag);
  auto* accel_w = writer(ecompass::dds::specs::kRawAccel);
  auto* gyro_w = writer(ecompass::dds::specs::kRawGyro);
  // Wait for every reader of each raw topic (VOLATILE readers miss what was written before, and
  // a sample written before its reader matched is not a loss): raw mag has the calibrator, raw
  // accel the calibrator and each fusion, raw gyro each fusion.
  const int fusions = restricted ? 2 : 1;
  const auto matched = [](eprosima::fastdds::dds::DataWriter* w) {
    eprosima::fastdds::dds::PublicationMatchedStatus st;
    w->get_publication_matched_status(st);
    return st.current_count;
  };
  const auto all_matched = [&] {
    return matched(mag_w) >= 1 && matched(accel_w) >= 1 + fusions && matched(gyro_w) >= fusions;
  };
  for (int i = 0; i < 3000 && !g_stop && !all_matched(); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  if (!all_matched()) {
    std::fprintf(stderr, "modules: the components' readers did not all match within 30 s\n");
    return 1;
  }
  std::vector<std::string> ids;
  for (int k = 0; k < n; ++k) ids.push_back("m" + std::to_string(k));
  const auto period =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / kRateHz));
  const auto start = Clock::now();
  const std::int64_t start_wall = ecompass::dds::wall_clock_ns();
  const auto ticks = static_cast<std::uint64_t>(seconds * kRateHz);
  std::uint64_t failed = 0;   // write() refused (history or instance limits, blocked too long)
  std::uint64_t written = 0;  // instants written, per module (each: gyro, accel, mag)
  auto write = [&failed](auto* w, auto& sample) {
    if (!w->write(&sample)) ++failed;  // Fast DDS 2.9: write(void*) returns bool
  };
  for (std::uint64_t tick = 0; tick < ticks && !g_stop; ++tick) {
    const auto due = start + tick * period;
    std::this_thread::sleep_until(due);
    const auto stamp = ecompass::dds::to_stamp(
        start_wall + std::chrono::duration_cast<std::chrono::nanoseconds>(due - start).count());
    for (int k = 0; k < n; ++k) {
      const double psi = 2.0 * M_PI * k / std::max(n, 1);
      GyroSample g;
      g.sensor_id(ids[k]), g.stamp(stamp), g.seq(tick);
      write(gyro_w, g);
      AccelSample a;
      a.sensor_id(ids[k]), a.stamp(stamp), a.seq(tick);
      a.specific_force_mps2(ecompass::dds::to_idl(Eigen::Vector3d(0, 0, -9.81)));
      write(accel_w, a);
      MagSample m;
      m.sensor_id(ids[k]), m.stamp(stamp), m.seq(tick);
      m.field_uT(
          ecompass::dds::to_idl(Eigen::Vector3d(20 * std::cos(psi), -20 * std::sin(psi), 45)));
      write(mag_w, m);
    }
    ++written;
  }
  for (auto* w : {mag_w, accel_w, gyro_w})
    w->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(5, 0));
  std::printf("write_failed %llu\nwritten %llu\n", static_cast<unsigned long long>(failed),
              static_cast<unsigned long long>(written));
  return 0;
}

struct Result {
  int n = 0;
  std::uint64_t written = 0, lost_fusion = 0, lost_calibrator = 0, headings = 0;
  bool writer_finished = false;  // the modules printed what they wrote (else: nominal count)
  long long write_failed = -1, udp_drops = -1;
  double cpu_modules = std::numeric_limits<double>::quiet_NaN(),
         cpu_calibrator = std::numeric_limits<double>::quiet_NaN(),
         cpu_fusion = std::numeric_limits<double>::quiet_NaN(),
         cpu_restricted = std::numeric_limits<double>::quiet_NaN();
  double p50_ms = std::numeric_limits<double>::quiet_NaN(),
         p99_ms = std::numeric_limits<double>::quiet_NaN();
};

// What the bench listens to: every heading's latency, the newest status of each component kind.
struct Listener {
  std::mutex* mutex = nullptr;
  std::vector<double> latency_ms;
  std::map<int, std::map<std::string, std::uint64_t>> counters;  // ComponentKind -> name -> value
  std::string restricted_id;
};

Result measure(int n, double seconds, const std::string& ecompass_bin, const std::string& self,
               bool restricted) {
  Result r;
  r.n = n;
  const std::string dir = "/tmp/bench_scale_" + std::to_string(getpid());
  Listener l;
  ecompass::dds::Subscriptions subs;
  ecompass::dds::Participant p(cfg("bench_sink"));
  auto binding = subs.bind();
  bool measuring = false;
  subs.add(p, ecompass::dds::specs::kHeading, [&](const Heading& h) {
    if (measuring && h.producer().to_string() != "bench-restricted") {
      l.latency_ms.push_back(
          static_cast<double>(ecompass::dds::wall_clock_ns() - ecompass::dds::to_ns(h.stamp())) *
          1e-6);
    }
  });
  subs.add(p, ecompass::dds::specs::kStatus, [&](const ComponentStatus& s) {
    if (s.component_id().to_string() == "bench-restricted") return;
    for (const auto& c : s.counters()) l.counters[s.kind()][c.name().to_string()] = c.value();
  });
  auto cal = std::make_unique<ChildProcess>(
      std::vector<std::string>{ecompass_bin, "calibrator", "--state", dir + "-{sensor}.json",
                               "--reset", "--id", "bench-calibrator"},
      "/dev/null");
  auto fus = std::make_unique<ChildProcess>(
      std::vector<std::string>{ecompass_bin, "fusion", "--id", "bench-fusion"}, "/dev/null");
  std::unique_ptr<ChildProcess> one;
  if (restricted) {
    one = std::make_unique<ChildProcess>(
        std::vector<std::string>{ecompass_bin, "fusion", "--sensor-id", "m0", "--id",
                                 "bench-restricted", "--strength", "1"},
        "/dev/null");
  }
  std::this_thread::sleep_for(std::chrono::seconds(3));
  const double warmup_s = 2.0;
  const long long drops0 = udp_receive_buffer_drops();
  auto modules = std::make_unique<ChildProcess>(
      std::vector<std::string>{self, "modules", std::to_string(n),
                               std::to_string(seconds + warmup_s), restricted ? "restricted" : ""},
      dir + "-modules.txt");
  std::this_thread::sleep_for(std::chrono::duration<double>(warmup_s));
  {
    std::lock_guard<std::mutex> lock(subs.mutex());
    measuring = true;
  }
  const double c0[4] = {cpu_seconds(modules->pid()), cpu_seconds(cal->pid()),
                        cpu_seconds(fus->pid()), one ? cpu_seconds(one->pid()) : std::nan("")};
  const auto t0 = Clock::now();
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
  const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
  const double c1[4] = {cpu_seconds(modules->pid()), cpu_seconds(cal->pid()),
                        cpu_seconds(fus->pid()), one ? cpu_seconds(one->pid()) : std::nan("")};
  {
    std::lock_guard<std::mutex> lock(subs.mutex());
    measuring = false;
  }
  modules->wait_for(std::chrono::seconds(30));
  const std::string& out = modules->output();
  if (const auto at = out.find("write_failed "); at != std::string::npos)
    r.write_failed = std::atoll(out.c_str() + at + 13);
  // What the modules wrote, per module and topic.
  if (const auto at = out.find("\nwritten "); at != std::string::npos) {
    r.written = std::strtoull(out.c_str() + at + 9, nullptr, 10);
    r.writer_finished = true;
  } else {
    // Still writing 30 s after its due end (it fell behind), or it failed (its readers did not
    // match): count loss against what it should have written.
    r.written = static_cast<std::uint64_t>((seconds + warmup_s) * kRateHz);
  }
  std::remove((dir + "-modules.txt").c_str());
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));  // two more status reports
  binding.unbind();
  fus->stop(), cal->stop();
  if (one) one->stop();
  for (int k = 0; k < n; ++k) std::remove((dir + "-m" + std::to_string(k) + ".json").c_str());
  const long long drops1 = udp_receive_buffer_drops();
  r.udp_drops = drops0 < 0 || drops1 < 0 ? -1 : drops1 - drops0;
  r.cpu_modules = 100.0 * (c1[0] - c0[0]) / wall;
  r.cpu_calibrator = 100.0 * (c1[1] - c0[1]) / wall;
  r.cpu_fusion = 100.0 * (c1[2] - c0[2]) / wall;
  r.cpu_restricted = 100.0 * (c1[3] - c0[3]) / wall;
  r.written *= static_cast<std::uint64_t>(n);
  auto& f = l.counters[COMPONENT_FUSION];
  auto& c = l.counters[COMPONENT_CALIBRATOR];
  const auto lost = [&](std::uint64_t in) { return in >= r.written ? 0 : r.written - in; };
  r.lost_fusion = lost(f["gyro_in"]) + lost(f["accel_in"]) + lost(f["mag_in"]);
  r.lost_calibrator = lost(c["mag_in"]) + lost(c["accel_in"]);
  auto v = l.latency_ms;
  r.headings = v.size();
  if (!v.empty()) {
    std::sort(v.begin(), v.end());
    r.p50_ms = v[v.size() / 2];
    r.p99_ms = v[std::min(v.size() - 1, v.size() * 99 / 100)];
  }
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  signal(SIGINT, on_signal);
  signal(SIGTERM, on_signal);
  setenv("ECOMPASS_LOOPBACK", "1", 1);
  if (argc >= 4 && std::string(argv[1]) == "modules")
    return run_modules(std::atoi(argv[2]), std::atof(argv[3]),
                       argc >= 5 && std::string(argv[4]) == "restricted");
  const double seconds = argc > 1 ? std::atof(argv[1]) : 20.0;
  if (!(kRateHz > 0.0 && kRateHz <= 1000.0) || !(seconds > 0.0)) {
    std::fprintf(stderr, "bench_scale: BENCH_RATE_HZ must be in (0, 1000] and SECONDS > 0\n");
    return 2;
  }
  const std::string ecompass_bin = std::string(ECOMPASS_BIN_DIR) + "/ecompass";
  if (!std::getenv("ECOMPASS_DOMAIN")) setenv("ECOMPASS_DOMAIN", "43", 1);
  const bool restricted = std::getenv("BENCH_RESTRICTED") != nullptr;
  std::vector<int> ns = {1, 4, 16, 64};
  if (const char* only = std::getenv("BENCH_N")) ns = {std::atoi(only)};
  std::printf("%d Hz per module, %.0f s per N; CPU in %% of one core\n", static_cast<int>(kRateHz),
              seconds);
  std::printf("%4s %10s %8s %8s %8s %8s %9s %8s %8s %8s %7s %7s %6s%s\n", "N", "samples",
              "w_failed", "udp_drop", "lost_fus", "lost_cal", "headings", "p50_ms", "p99_ms",
              "cpu_mods", "cpu_cal", "cpu_fus", "load1", restricted ? "  cpu_fus(m0 only)" : "");
  for (int n : ns) {
    if (g_stop) break;
    const Result r = measure(n, seconds, ecompass_bin, argv[0], restricted);
    double load[1] = {std::numeric_limits<double>::quiet_NaN()};
    getloadavg(load, 1);
    std::printf("%4d %10llu %8lld %8lld %8llu %8llu %9llu %8.2f %8.2f %8.1f %7.1f %7.1f %6.1f", r.n,
                static_cast<unsigned long long>(r.written * 3), r.write_failed, r.udp_drops,
                static_cast<unsigned long long>(r.lost_fusion),
                static_cast<unsigned long long>(r.lost_calibrator),
                static_cast<unsigned long long>(r.headings), r.p50_ms, r.p99_ms, r.cpu_modules,
                r.cpu_calibrator, r.cpu_fusion, load[0]);
    if (restricted) std::printf("  %8.1f", r.cpu_restricted);
    std::printf("\n");
    if (!r.writer_finished)
      std::printf(
          "     N=%d: the modules' writer did not report what it wrote (still writing 30 s "
          "after its due end, or it failed): samples and loss are against the nominal count\n",
          r.n);
    std::fflush(stdout);
  }
  return 0;
}
