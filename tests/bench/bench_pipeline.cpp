// bench_pipeline: end-to-end latency of the DDS pipeline beside a bare Fast DDS relay of the same
// shape, measured in the same run, plus CPU and resident memory per component.
//   bench_pipeline [SECONDS_PER_RUN=15]      (env BENCH_RATE=100 or 1000: that rate only;
//                                            BENCH_RUNS=3: runs, the summary takes the median;
//                                            BENCH_SHAPE=classic|fd|combined: see reader_shape)
// Pipeline: `ecompass reader --sim static` -> calibrator -> fusion -> this subscriber; latency =
// arrival of ecompass/heading minus its stamp (the stamp of the newest sample used, which the
// in-process simulator sets to the frame's due time; on a live bus it is the kernel receive
// timestamp). Relay, of the same shape: a source writes MagSample stamped with its due time ->
// hop (the sample topics' QoS, as the calibrator writes) -> hop (the heading's QoS: deadline,
// liveliness, durable, exclusive; Fast DDS 2.9 restarts the deadline timer on every write) ->
// this subscriber (the heading reader's QoS); no computation. "relay hop" is the first hop's
// CPU, the floor for a component; "heading hop" the second's, the floor for the fusion.
// The relay alone, then the pipeline alone. Both at 100 Hz and 1 kHz per sensor.
// DDS stays on 127.0.0.1 (ECOMPASS_LOOPBACK=1 is forced).
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "child_process.hpp"
#include "ecompass.h"
#include "ecompass/dds/participant.hpp"
#include "ecompass/dds/time.hpp"
#include "ecompass/dds/topics.hpp"
#include "ecompassPubSubTypes.h"

namespace {
using Clock = std::chrono::steady_clock;
using namespace ecompass;

volatile sig_atomic_t g_stop = 0;
void on_signal(int) {
  g_stop = 1;
}

ecompass::dds::ParticipantConfig cfg(const char* name) {
  ecompass::dds::ParticipantConfig c;
  c.name = name;
  c.loopback_only = true;
  return ecompass::dds::with_environment(c);
}

using ecompass::cli::ChildProcess;
std::unique_ptr<ChildProcess> spawn(std::vector<std::string> args) {
  return std::make_unique<ChildProcess>(std::move(args), "/dev/null");
}

struct ProcSample {
  double cpu_s = 0;  // utime + stime
  double rss_mb = 0;
};
ProcSample proc(pid_t pid) {
  ProcSample s;
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  std::getline(stat, line);
  auto rp = line.rfind(')');
  if (rp != std::string::npos) {
    std::istringstream in(line.substr(rp + 2));
    std::string f;
    std::vector<std::string> fields;
    while (in >> f) fields.push_back(f);
    if (fields.size() > 13) {
      s.cpu_s = (std::stod(fields[11]) + std::stod(fields[12])) /
                static_cast<double>(sysconf(_SC_CLK_TCK));
    }
  }
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  while (std::getline(status, line)) {
    if (line.rfind("VmRSS:", 0) == 0) s.rss_mb = std::stod(line.substr(6)) / 1024.0;
  }
  return s;
}

struct Stats {
  double p50 = std::numeric_limits<double>::quiet_NaN(),
         p99 = std::numeric_limits<double>::quiet_NaN();
  std::size_t n = 0;
};
Stats stats(std::vector<double> v) {
  Stats s;
  s.n = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  s.p50 = v[v.size() / 2];
  s.p99 = v[std::min(v.size() - 1, v.size() * 99 / 100)];
  return s;
}

template <typename T, typename PubSub>
std::vector<double> collect(const char* topic, const char* profile, double seconds,
                            double warmup_s) {
  ecompass::dds::Participant p(cfg("bench_sink"));
  auto& reader = p.create_reader(p.topic<PubSub>(topic), p.reader_qos(profile));
  std::vector<double> lat_us;
  const auto start = Clock::now();
  const auto end = start + std::chrono::duration<double>(seconds);
  while (Clock::now() < end && !g_stop) {
    reader.wait_for_unread_message(eprosima::fastrtps::Duration_t(0, 50000000));
    T s;
    eprosima::fastdds::dds::SampleInfo info;
    while (reader.take_next_sample(&s, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      const double l =
          static_cast<double>(ecompass::dds::wall_clock_ns() - ecompass::dds::to_ns(s.stamp())) *
          1e-3;
      if (Clock::now() - start > std::chrono::duration<double>(warmup_s)) lat_us.push_back(l);
    }
  }
  return lat_us;
}

// --- bare relay processes ---
int run_source(double rate, double seconds) {
  ecompass::dds::Participant p(cfg("bench_source"));
  auto& w = p.create_writer(p.topic<MagSamplePubSubType>("bench/source"),
                            p.writer_qos("ecompass.sample.writer"));
  const auto period =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / rate));
  const auto start = Clock::now();
  const std::int64_t start_wall_ns = ecompass::dds::wall_clock_ns();
  auto next = start;
  const auto end = next + std::chrono::duration<double>(seconds);
  std::uint64_t seq = 0;
  while (!g_stop && Clock::now() < end) {
    // Stamped with the due time, as the pipeline's simulator stamps a frame (a live bus: the
    // kernel's receive time): both latencies include the first hop's wake-up.
    std::this_thread::sleep_until(next);
    MagSample m;
    m.sensor_id("bench");
    m.seq(seq++);
    m.stamp(ecompass::dds::to_stamp(
        start_wall_ns +
        std::chrono::duration_cast<std::chrono::nanoseconds>(next - start).count()));
    w.write(&m);
    next += period;
  }
  return 0;
}

// Relay: takes and forwards in Fast DDS's receive thread, as the pipeline's components do (no
// hand-off to a user thread per sample).
class ForwardListener : public eprosima::fastdds::dds::DataReaderListener {
 public:
  explicit ForwardListener(eprosima::fastdds::dds::DataWriter& w) : w_(w) {}
  void on_data_available(eprosima::fastdds::dds::DataReader* r) override {
    MagSample m;
    eprosima::fastdds::dds::SampleInfo info;
    while (r->take_next_sample(&m, &info) == ReturnCode_t::RETCODE_OK) {
      if (info.valid_data) w_.write(&m);
    }
  }

 private:
  eprosima::fastdds::dds::DataWriter& w_;
};

// `writer_profile`: the sample topics' by default; the heading's (deadline, liveliness, durable,
// exclusive) for the floor of a hop that must offer what ecompass/heading offers.
int run_relay(const std::string& in, const std::string& out, const std::string& writer_profile) {
  ecompass::dds::Participant p(cfg("bench_relay"));
  auto& w = p.create_writer(p.topic<MagSamplePubSubType>(out), p.writer_qos(writer_profile));
  ForwardListener listener(w);
  p.create_reader(p.topic<MagSamplePubSubType>(in), p.reader_qos("ecompass.sample.reader"),
                  &listener, eprosima::fastdds::dds::StatusMask::data_available());
  while (!g_stop) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  return 0;
}

// One rate's figures from one run: the relay and the pipeline measured back to back.
struct RateRun {
  Stats relay, pipe;
  double cpu_source = std::numeric_limits<double>::quiet_NaN(),
         cpu_relay_hop = std::numeric_limits<double>::quiet_NaN();
  // A hop that writes with the heading's QoS (Fast DDS 2.9 restarts the deadline timer on every
  // write, waking its event thread): the floor for the fusion, whose output is the heading.
  double cpu_heading_hop = std::numeric_limits<double>::quiet_NaN();
  double cpu[3] = {std::numeric_limits<double>::quiet_NaN(),
                   std::numeric_limits<double>::quiet_NaN(),
                   std::numeric_limits<double>::quiet_NaN()};  // reader, calibrator, fusion
  double rss_mb[3] = {std::numeric_limits<double>::quiet_NaN(),
                      std::numeric_limits<double>::quiet_NaN(),
                      std::numeric_limits<double>::quiet_NaN()};
  double load1 =
      std::numeric_limits<double>::quiet_NaN();  // load average over the last minute, at the end
};
const char* const kComponents[3] = {"reader", "calibrator", "fusion"};

// The bare relay, of the pipeline's shape: source -> hop (sample QoS, as the calibrator writes)
// -> hop (the heading's QoS, as the fusion writes) -> sink (the heading reader's QoS).
struct RelayChain {
  std::unique_ptr<ChildProcess> sample_hop, heading_hop, source;
  RelayChain(const std::string& self, const std::string& rate, double seconds) {
    heading_hop = spawn({self, "relay", "bench/hop1", "bench/hop2", "ecompass.heading.writer"});
    sample_hop = spawn({self, "relay", "bench/source", "bench/hop1", "ecompass.sample.writer"});
    std::this_thread::sleep_for(std::chrono::seconds(2));
    source = spawn({self, "source", rate, std::to_string(seconds + 4)});
  }
  std::vector<pid_t> pids() const { return {source->pid(), sample_hop->pid(), heading_hop->pid()}; }
  void stop() { source->stop(), sample_hop->stop(), heading_hop->stop(); }
};

// How the samples travel (env BENCH_SHAPE): "classic" (default: one classic CAN frame per
// sensor, ecompass/raw/accel + raw/gyro), "fd" (one CAN FD frame per instant, the same topics),
// "combined" (FD frames, accelerometer and gyroscope as one ecompass/raw/imu sample).
std::string shape_name() {
  const char* s = std::getenv("BENCH_SHAPE");
  return s != nullptr ? s : "classic";
}
std::vector<std::string> reader_shape() {
  const std::string s = shape_name();
  if (s == "fd") return {"--fd"};
  if (s == "combined") return {"--fd", "--imu-topic", "combined"};
  return {};
}

struct Pipeline {
  std::string state;
  std::unique_ptr<ChildProcess> reader, calibrator, fusion;
  Pipeline(const std::string& ecompass_bin, const std::string& rate, double seconds)
      : state("/tmp/bench_pipeline_" + std::to_string(getpid()) + "-state.json") {
    calibrator = spawn({ecompass_bin, "calibrator", "--state", state, "--reset"});
    fusion = spawn({ecompass_bin, "fusion"});
    std::vector<std::string> args = {ecompass_bin,     "reader",
                                     "--sim",          "static",
                                     "--sim-duration", std::to_string(seconds + 6),
                                     "--mag-rate",     rate,
                                     "--accel-rate",   rate,
                                     "--gyro-rate",    rate};
    const auto shape = reader_shape();
    args.insert(args.end(), shape.begin(), shape.end());
    reader = spawn(args);
    std::this_thread::sleep_for(std::chrono::seconds(3));
  }
  std::vector<pid_t> pids() const { return {reader->pid(), calibrator->pid(), fusion->pid()}; }
  void stop() {
    reader->stop(), fusion->stop(), calibrator->stop();
    std::remove(state.c_str());
  }
};

// % of one core each process used between two snapshots `wall` seconds apart.
std::vector<double> cpu_percent(const std::vector<pid_t>& pids, const std::vector<ProcSample>& a,
                                double wall) {
  std::vector<double> out;
  for (std::size_t i = 0; i < pids.size(); ++i) {
    out.push_back(100.0 * (proc(pids[i]).cpu_s - a[i].cpu_s) / wall);
  }
  return out;
}
std::vector<ProcSample> snapshot(const std::vector<pid_t>& pids) {
  std::vector<ProcSample> out;
  for (pid_t p : pids) out.push_back(proc(p));
  return out;
}

std::vector<double> collect_relay(double seconds) {
  return collect<MagSample, MagSamplePubSubType>("bench/hop2", "ecompass.heading.reader", seconds,
                                                 2);
}
std::vector<double> collect_headings(double seconds) {
  return collect<Heading, HeadingPubSubType>(ecompass::dds::topics::kHeading,
                                             "ecompass.heading.reader", seconds, 1);
}

void store(RateRun& run, const std::vector<double>& relay_cpu, const std::vector<double>& pipe_cpu,
           const Pipeline& pipe) {
  run.cpu_source = relay_cpu[0], run.cpu_relay_hop = relay_cpu[1];
  run.cpu_heading_hop = relay_cpu[2];
  for (int i = 0; i < 3; ++i) run.cpu[i] = pipe_cpu[i];
  run.rss_mb[0] = proc(pipe.reader->pid()).rss_mb;
  run.rss_mb[1] = proc(pipe.calibrator->pid()).rss_mb;
  run.rss_mb[2] = proc(pipe.fusion->pid()).rss_mb;
}

// Back to back: the relay chain alone, then the pipeline alone.
void measure(RateRun& run, const std::string& r, double seconds, const std::string& self,
             const std::string& ecompass_bin) {
  RelayChain relay(self, r, seconds);
  auto r0 = snapshot(relay.pids());
  auto t0 = Clock::now();
  run.relay = stats(collect_relay(seconds + 2));
  const auto relay_cpu =
      cpu_percent(relay.pids(), r0, std::chrono::duration<double>(Clock::now() - t0).count());
  relay.stop();
  Pipeline pipe(ecompass_bin, r, seconds);
  auto c0 = snapshot(pipe.pids());
  t0 = Clock::now();
  run.pipe = stats(collect_headings(seconds));
  store(run, relay_cpu,
        cpu_percent(pipe.pids(), c0, std::chrono::duration<double>(Clock::now() - t0).count()),
        pipe);
  pipe.stop();
}

RateRun measure_rate(int rate, double seconds, const std::string& self,
                     const std::string& ecompass_bin) {
  RateRun run;
  const std::string r = std::to_string(rate);
  measure(run, r, seconds, self, ecompass_bin);
  double load[1] = {std::numeric_limits<double>::quiet_NaN()};
  getloadavg(load, 1);
  run.load1 = load[0];
  return run;
}

void print_run(int rate, const RateRun& run) {
  const std::string hz = std::to_string(rate) + " Hz";
  std::printf("%-10s %-8s %10.0f %10.0f %8zu   (load average %.1f)\n", "relay", hz.c_str(),
              run.relay.p50, run.relay.p99, run.relay.n, run.load1);
  // The middleware's own floor for comparison: one topic at this rate, written / relayed.
  std::printf("    %-11s CPU %5.2f %% of one core (writes %d samples/s)\n", "source",
              run.cpu_source, rate);
  std::printf("    %-11s CPU %5.2f %% of one core (takes and writes %d samples/s)\n", "relay hop",
              run.cpu_relay_hop, rate);
  std::printf("    %-11s CPU %5.2f %% of one core (the second, writing with the heading's QoS)\n",
              "heading hop", run.cpu_heading_hop);
  std::printf("%-10s %-8s %10.0f %10.0f %8zu   p50 ratio %.2f x relay\n", "pipeline", hz.c_str(),
              run.pipe.p50, run.pipe.p99, run.pipe.n, run.pipe.p50 / run.relay.p50);
  for (int i = 0; i < 3; ++i) {
    std::printf("    %-11s CPU %5.2f %% of one core (%.2f x relay hop), RSS %6.1f MB",
                kComponents[i], run.cpu[i], run.cpu[i] / run.cpu_relay_hop, run.rss_mb[i]);
    if (i == 2) std::printf(" (%.2f x heading hop)", run.cpu[i] / run.cpu_heading_hop);
    std::printf("\n");
  }
  std::fflush(stdout);
}

double median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// The criteria per rate, over the runs: median p50 ratio (<= 1.3) and the median CPU
// of each component over the relay hop of the same run (<= 1.5).
void print_summary(int rate, const std::vector<RateRun>& runs) {
  auto med = [&](auto f) {
    std::vector<double> v;
    for (const auto& r : runs) v.push_back(f(r));
    return median(v);
  };
  std::printf(
      "median of %zu runs at %d Hz: p50 %.0f us vs relay %.0f us = %.2f x (target <= 1.3);"
      " relay hop CPU %.2f %%",
      runs.size(), rate, med([](const RateRun& r) { return r.pipe.p50; }),
      med([](const RateRun& r) { return r.relay.p50; }),
      med([](const RateRun& r) { return r.pipe.p50 / r.relay.p50; }),
      med([](const RateRun& r) { return r.cpu_relay_hop; }));
  for (int i = 0; i < 3; ++i) {
    std::printf("; %s %.2f %% = %.2f x", kComponents[i],
                med([i](const RateRun& r) { return r.cpu[i]; }),
                med([i](const RateRun& r) { return r.cpu[i] / r.cpu_relay_hop; }));
  }
  std::printf(" (target <= 1.5 x); fusion over the heading-QoS hop (CPU %.2f %%) %.2f x",
              med([](const RateRun& r) { return r.cpu_heading_hop; }),
              med([](const RateRun& r) { return r.cpu[2] / r.cpu_heading_hop; }));
  std::printf("; load average %.1f-%.1f\n",
              std::min_element(runs.begin(), runs.end(),
                               [](const RateRun& a, const RateRun& b) { return a.load1 < b.load1; })
                  ->load1,
              std::max_element(runs.begin(), runs.end(), [](const RateRun& a, const RateRun& b) {
                return a.load1 < b.load1;
              })->load1);
}

}  // namespace

int main(int argc, char** argv) {
  signal(SIGINT, on_signal);
  signal(SIGTERM, on_signal);
  setenv("ECOMPASS_LOOPBACK", "1", 1);
  const std::string self = argv[0];
  if (argc >= 4 && std::string(argv[1]) == "source")
    return run_source(std::atof(argv[2]), std::atof(argv[3]));
  if (argc >= 4 && std::string(argv[1]) == "relay")
    return run_relay(argv[2], argv[3], argc >= 5 ? argv[4] : "ecompass.sample.writer");
  const double seconds = argc > 1 ? std::atof(argv[1]) : 15.0;
  const std::string ecompass_bin = std::string(ECOMPASS_BIN_DIR) + "/ecompass";
  if (!std::getenv("ECOMPASS_DOMAIN")) setenv("ECOMPASS_DOMAIN", "42", 1);
  const int runs =
      std::getenv("BENCH_RUNS") ? std::max(1, std::atoi(std::getenv("BENCH_RUNS"))) : 3;

  const std::string shape = shape_name();
  if (shape != "classic" && shape != "fd" && shape != "combined") {
    std::fprintf(stderr, "BENCH_SHAPE: '%s' is none of classic, fd, combined\n", shape.c_str());
    return 2;
  }
  std::printf("samples travel as: %s\n", shape.c_str());
  std::printf("%-10s %-8s %10s %10s %8s\n", "path", "rate", "p50_us", "p99_us", "samples");
  std::vector<int> rates = {100, 1000};
  if (const char* only = std::getenv("BENCH_RATE")) rates = {std::atoi(only)};
  std::map<int, std::vector<RateRun>> all;
  for (int k = 0; k < runs && !g_stop; ++k) {
    std::printf("run %d of %d\n", k + 1, runs);
    for (int rate : rates) {
      if (g_stop) break;
      all[rate].push_back(measure_rate(rate, seconds, self, ecompass_bin));
      print_run(rate, all[rate].back());
    }
  }
  for (const auto& [rate, rate_runs] : all) print_summary(rate, rate_runs);
  return 0;
}
