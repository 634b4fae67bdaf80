// bench_soak: the whole pipeline at 1 kHz for a long time (issue 14, "Faults and soak").
//   bench_soak [SECONDS=1800]   env SOAK_RATE (Hz, default 1000), SOAK_WINDOW_S (latency window,
//                               default 300), SOAK_WARMUP_S (default 120), SOAK_RSS_PERIOD_S (10)
// Pipeline: `ecompass reader --sim static` (mag, accel and gyro at SOAK_RATE) -> calibrator ->
// fusion, started as child processes through the real command line, and this subscriber on
// ecompass/raw/mag, ecompass/calibrated/mag and ecompass/heading. It reports
//   * loss: per topic, samples missing from the seq sequence (seq counts per topic and sensor
//     from 0, idl/ecompass.idl) after the first one seen; raw and calibrated mag are KEEP_ALL
//     RELIABLE, so any gap there is a lost sample. The heading writer is KEEP_LAST 1 by design
//     (a late reader wants the newest heading), so a heading gap is a sample overwritten before
//     it was sent, reported separately;
//   * resident memory (VmRSS) of each component sampled every SOAK_RSS_PERIOD_S: the value at the
//     end of the warm-up, the maximum after it and the final value (target: growth < 1 MB);
//   * heading latency (arrival minus stamp, the stamp being the simulated frame's due time)
//     p50 / p99 / max per window (target: p99 stable from window to window).
// Not a pass/fail test: it prints the figures and a verdict line. DDS stays on 127.0.0.1
// (ECOMPASS_LOOPBACK=1 is forced); run it under tests/support/in_private_netns.sh as well.
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "child_process.hpp"
#include "ecompass.h"
#include "ecompass/dds/data_callback.hpp"
#include "ecompass/dds/participant.hpp"
#include "ecompass/dds/time.hpp"
#include "ecompass/dds/topics.hpp"
#include "ecompassPubSubTypes.h"

namespace {
using Clock = std::chrono::steady_clock;
using ecompass::cli::ChildProcess;

volatile sig_atomic_t g_stop = 0;
void on_signal(int) {
  g_stop = 1;
}

double env_or(const char* name, double fallback) {
  const char* v = std::getenv(name);
  return v != nullptr ? std::atof(v) : fallback;
}

// Resident set size of `pid` in kB from /proc/PID/status; -1 when the process is gone.
long rss_kb(pid_t pid) {
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::atol(line.c_str() + 6);
  }
  return -1;
}

// Seq bookkeeping of one topic: every seq after the first seen must follow the previous one.
struct SeqTrack {
  std::map<std::string, std::uint64_t> last;  // per sensor_id
  std::uint64_t received = 0;
  std::uint64_t missing = 0;        // seq values skipped
  std::uint64_t not_advancing = 0;  // a seq equal to or below the previous one
  void see(const std::string& sensor, std::uint64_t seq) {
    ++received;
    auto it = last.find(sensor);
    if (it != last.end()) {
      if (seq <= it->second) {
        ++not_advancing;
        return;
      }
      missing += seq - it->second - 1;
    }
    last[sensor] = seq;
  }
};

struct Percentiles {
  double p50 = std::numeric_limits<double>::quiet_NaN(),
         p99 = std::numeric_limits<double>::quiet_NaN(),
         max = std::numeric_limits<double>::quiet_NaN();
};
Percentiles percentiles(std::vector<double> v) {
  Percentiles p;
  if (v.empty()) return p;
  std::sort(v.begin(), v.end());
  p.p50 = v[v.size() / 2];
  p.p99 = v[std::min(v.size() - 1, v.size() * 99 / 100)];
  p.max = v.back();
  return p;
}

// What the subscriber collects in Fast DDS's receive thread (guarded by the callback's mutex).
struct Observed {
  SeqTrack raw_mag, calibrated_mag, heading;
  std::vector<double> window_latency_us;  // heading latencies of the current window
  bool record_latency = false;
};

template <typename Sample>
void take_all(eprosima::fastdds::dds::DataReader& reader, SeqTrack& track,
              std::vector<double>* latency_us) {
  Sample s;
  eprosima::fastdds::dds::SampleInfo info;
  while (reader.take_next_sample(&s, &info) == ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    track.see(s.sensor_id().to_string(), s.seq());
    if (latency_us != nullptr) {
      latency_us->push_back(
          static_cast<double>(ecompass::dds::wall_clock_ns() - ecompass::dds::to_ns(s.stamp())) *
          1e-3);
    }
  }
}

struct Component {
  const char* name;
  std::unique_ptr<ChildProcess> process;
  long rss_after_warmup_kb = -1, rss_max_kb = -1, rss_last_kb = -1;
};

}  // namespace

int main(int argc, char** argv) {
  signal(SIGINT, on_signal);
  signal(SIGTERM, on_signal);
  setenv("ECOMPASS_LOOPBACK", "1", 1);
  if (!std::getenv("ECOMPASS_DOMAIN")) setenv("ECOMPASS_DOMAIN", "43", 1);
  const double seconds = argc > 1 ? std::atof(argv[1]) : 1800.0;
  const std::string rate = std::to_string(static_cast<int>(env_or("SOAK_RATE", 1000)));
  const double window_s = env_or("SOAK_WINDOW_S", 300);
  const double warmup_s = env_or("SOAK_WARMUP_S", 120);
  const double rss_period_s = env_or("SOAK_RSS_PERIOD_S", 10);
  const std::string ecompass_bin = std::string(ECOMPASS_BIN_DIR) + "/ecompass";
  const std::string state = "/tmp/bench_soak_" + std::to_string(getpid()) + "-state.json";

  Observed seen;
  ecompass::dds::DataCallback on_data;
  ecompass::dds::ParticipantConfig cfg;
  cfg.name = "bench_soak";
  cfg.loopback_only = true;
  ecompass::dds::Participant p(ecompass::dds::with_environment(cfg));
  auto binding = on_data.bind([&](eprosima::fastdds::dds::DataReader& r) {
    const std::string topic = r.get_topicdescription()->get_name();
    if (topic == ecompass::dds::topics::kRawMag) {
      take_all<ecompass::MagSample>(r, seen.raw_mag, nullptr);
    } else if (topic == ecompass::dds::topics::kCalibratedMag) {
      take_all<ecompass::CalibratedMagSample>(r, seen.calibrated_mag, nullptr);
    } else {
      take_all<ecompass::Heading>(r, seen.heading,
                                  seen.record_latency ? &seen.window_latency_us : nullptr);
    }
  });
  p.create_reader(p.topic<ecompass::MagSamplePubSubType>(ecompass::dds::topics::kRawMag),
                  p.reader_qos("ecompass.sample.reader"), on_data);
  p.create_reader(
      p.topic<ecompass::CalibratedMagSamplePubSubType>(ecompass::dds::topics::kCalibratedMag),
      p.reader_qos("ecompass.sample.reader"), on_data);
  p.create_reader(p.topic<ecompass::HeadingPubSubType>(ecompass::dds::topics::kHeading),
                  p.reader_qos("ecompass.heading.reader"), on_data);

  std::vector<Component> parts;
  parts.push_back({"calibrator", std::make_unique<ChildProcess>(
                                     std::vector<std::string>{ecompass_bin, "calibrator", "--state",
                                                              state, "--reset"},
                                     "/dev/null")});
  parts.push_back({"fusion", std::make_unique<ChildProcess>(
                                 std::vector<std::string>{ecompass_bin, "fusion"}, "/dev/null")});
  std::this_thread::sleep_for(std::chrono::seconds(3));  // discovery before the first sample
  parts.push_back({"reader", std::make_unique<ChildProcess>(
                                 std::vector<std::string>{
                                     ecompass_bin, "reader", "--sim", "static", "--sim-duration",
                                     std::to_string(seconds + 60), "--mag-rate", rate,
                                     "--accel-rate", rate, "--gyro-rate", rate},
                                 "/dev/null")});

  std::printf("soak: %s Hz per sensor, %.0f s, latency windows of %.0f s, warm-up %.0f s\n",
              rate.c_str(), seconds, window_s, warmup_s);
  std::printf("%-8s %8s %10s %10s %10s %10s %10s %10s\n", "window", "end_s", "headings", "p50_us",
              "p99_us", "max_us", "raw_lost", "hdg_gaps");
  std::fflush(stdout);
  const auto start = Clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - start).count(); };
  double next_rss = 0, next_window = window_s;
  int window = 0;
  bool warm = false;
  {
    std::lock_guard<std::mutex> lock(on_data.mutex());
    seen.record_latency = true;
  }
  auto print_window = [&](double t) {
    std::vector<double> lat;
    std::uint64_t headings = 0, raw_lost = 0, hdg_gaps = 0;
    {
      std::lock_guard<std::mutex> lock(on_data.mutex());
      lat.swap(seen.window_latency_us);
      headings = seen.heading.received;
      raw_lost = seen.raw_mag.missing + seen.calibrated_mag.missing;
      hdg_gaps = seen.heading.missing;
    }
    const Percentiles q = percentiles(std::move(lat));
    std::printf("%-8d %8.0f %10" PRIu64 " %10.0f %10.0f %10.0f %10" PRIu64 " %10" PRIu64 "\n",
                ++window, t, headings, q.p50, q.p99, q.max, raw_lost, hdg_gaps);
    std::fflush(stdout);
  };
  while (!g_stop && elapsed() < seconds) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    const double t = elapsed();
    if (t >= next_rss) {
      next_rss += rss_period_s;
      for (auto& c : parts) {
        c.rss_last_kb = rss_kb(c.process->pid());
        if (!warm && t >= warmup_s) c.rss_after_warmup_kb = c.rss_last_kb;
        if (t >= warmup_s) c.rss_max_kb = std::max(c.rss_max_kb, c.rss_last_kb);
      }
      if (t >= warmup_s) warm = true;
    }
    if (t >= next_window) {
      next_window += window_s;
      print_window(t);
    }
  }
  const double ran_s = elapsed();
  if (ran_s > next_window - window_s + 1) print_window(ran_s);  // the last, partial window
  bool all_alive = true;
  for (auto& c : parts) {
    if (rss_kb(c.process->pid()) < 0 || !c.process->running()) all_alive = false;
  }
  for (auto it = parts.rbegin(); it != parts.rend(); ++it) it->process->stop();
  binding.unbind();
  std::remove(state.c_str());

  std::printf("ran %.0f s; components alive to the end: %s\n", ran_s, all_alive ? "yes" : "NO");
  const SeqTrack* tracks[3] = {&seen.raw_mag, &seen.calibrated_mag, &seen.heading};
  const char* names[3] = {"raw/mag", "calibrated/mag", "heading"};
  for (int i = 0; i < 3; ++i) {
    std::printf("  %-15s received %10" PRIu64 ", missing from seq %8" PRIu64
                ", not advancing %" PRIu64 "\n",
                names[i], tracks[i]->received, tracks[i]->missing, tracks[i]->not_advancing);
  }
  bool rss_ok = true;
  for (const auto& c : parts) {
    const long growth = c.rss_last_kb - c.rss_after_warmup_kb;
    if (c.rss_max_kb - c.rss_after_warmup_kb >= 1024) rss_ok = false;
    std::printf(
        "  %-10s RSS after warm-up %7.1f MB, max %7.1f MB, final %7.1f MB, growth %+6.0f kB\n",
        c.name, c.rss_after_warmup_kb / 1024.0, c.rss_max_kb / 1024.0, c.rss_last_kb / 1024.0,
        static_cast<double>(growth));
  }
  const bool no_loss =
      seen.raw_mag.missing == 0 && seen.calibrated_mag.missing == 0 && seen.raw_mag.received > 0;
  std::printf("verdict: loss %s, RSS growth %s, alive %s\n", no_loss ? "none" : "SEEN",
              rss_ok ? "< 1 MB" : ">= 1 MB", all_alive ? "yes" : "NO");
  return no_loss && rss_ok && all_alive ? 0 : 1;
}
