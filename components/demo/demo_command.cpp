// `ecompass demo`: the whole pipeline on one machine, each component its own process on
// loopback: the simulator inside `ecompass reader --sim demo` (or a real bus with --can IFACE),
// `ecompass calibrator`, `ecompass fusion`, and this process as a subscriber showing live in the
// terminal: calibration progress, then heading, pitch and roll against the simulator's truth.
// Ctrl-C stops all of it cleanly (every child gets SIGINT and flushes its state).
#include <spdlog/spdlog.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <thread>

#include "../tools/topic_format.hpp"
#include "child_process.hpp"
#include "commands.hpp"
#include "ecompass.h"
#include "ecompass/component/common_options.hpp"
#include "ecompass/component/option_checks.hpp"
#include "ecompass/component/shutdown.hpp"
#include "ecompass/dds/participant.hpp"
#include "ecompass/dds/sensor_table.hpp"
#include "ecompass/dds/subscription.hpp"
#include "ecompass/dds/time.hpp"
#include "ecompass/dds/topics.hpp"
#include "ecompass/sim/sample_generator.hpp"
#include "ecompass/sim/trajectory.hpp"
#include "ecompassPubSubTypes.h"
#include "sim_field.hpp"

namespace ecompass::cli {

namespace {

struct DemoConfig {
  component::CommonOptions common;
  std::string can;
  double sim_duration = 90.0;
  std::uint64_t seed = 7;
  std::string filter = "ekf";
  bool plain = false;  // no terminal redraw: one block per second (also when stdout is no tty)
  // Where the simulated drive is: the World Magnetic Model gives the simulated field there and
  // the fusion's declination, so the demo shows true heading beside magnetic.
  std::vector<double> position{52.5163, 13.3777, 35.0};  // Berlin, Brandenburg Gate
};

// One component of the demo: its name (for messages) and its process, logging to its own file.
struct DemoChild {
  DemoChild(std::string n, std::vector<std::string> args, std::string log_file)
      : name(std::move(n)), log(std::move(log_file)), process(std::move(args), log) {}
  std::string name, log;
  ChildProcess process;
  bool reported = false;  // its end has been said
};

double wrap180(double d) {
  d = std::fmod(d + 180.0, 360.0);
  if (d < 0) d += 360.0;
  return d - 180.0;
}

std::string self_exe() {
  std::error_code ec;
  auto p = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::string("ecompass") : p.string();
}

// What the demo shows, updated by the subscription handlers (under their mutex).
struct DemoView {
  std::string sensor;
  std::int64_t t0 = 0;
  const sim::SampleGenerator* truth = nullptr;
  MagCalibration cal{};
  bool have_cal = false;
  Heading h{};
  bool have_heading = false;
  std::map<std::string, ComponentStatus> statuses;
  double err_sq = 0;
  std::uint64_t err_n = 0, headings = 0;

  void on_heading(const Heading& hs) {
    if (hs.sensor_id().to_string() != sensor) return;
    h = hs;
    have_heading = true;
    ++headings;
    if (truth && have_cal &&
        !(h.status_flags() & (HEADING_FLAG_INITIALIZING | HEADING_FLAG_STALE_INPUT))) {
      const double e =
          wrap180(h.magnetic_heading_deg() -
                  truth->truth((dds::to_ns(h.stamp()) - t0) * 1e-9).magnetic_heading_deg);
      err_sq += e * e;
      ++err_n;
    }
  }
  double rms() const {
    return err_n ? std::sqrt(err_sq / static_cast<double>(err_n)) : std::nan("");
  }

  // Each line is a list of segments: the terminal view folds them to its width, so no line
  // ever wraps (a wrapped line is what left stale copies behind on every redraw).
  using Segments = std::vector<std::string>;

  Segments calibration_line() const {
    double progress = std::nan("");
    for (const auto& [id, st] : statuses) {
      if (st.kind() == COMPONENT_CALIBRATOR) progress = st.progress_pct();
    }
    if (!have_cal) {
      return {"calibration: collecting,",
              fmt::format("coverage {:5.1f}%", std::isnan(progress) ? 0.0 : progress),
              "(tumble the module)"};
    }
    return {fmt::format("calibration #{}: {} fit,", cal.seq(), tools::model_name(cal.model())),
            fmt::format("field {:.1f} uT,", cal.field_uT()),
            fmt::format("fit error {:.2f}%,", cal.fit_error_pct()),
            fmt::format("heading sigma {:.2f} deg,", cal.heading_uncertainty_deg()),
            fmt::format("hard iron ({:.1f}, {:.1f}, {:.1f}) uT", cal.hard_iron_uT().x(),
                        cal.hard_iron_uT().y(), cal.hard_iron_uT().z())};
  }
  // The headline, the truth line and the fusion's status row all describe the same sample, h.
  std::string heading_text() const {
    if (!std::isfinite(h.true_heading_deg()))
      return fmt::format("heading {:5.1f} deg magnetic", h.magnetic_heading_deg());
    return fmt::format("heading {:5.1f} deg true (magnetic {:5.1f}, declination {:+.1f})",
                       h.true_heading_deg(), h.magnetic_heading_deg(), h.declination_deg());
  }
  Segments heading_line() const {
    if (!have_heading) return {"heading: waiting for the fusion component..."};
    return {heading_text(), fmt::format("+-{:4.2f}", h.heading_sigma_deg()),
            fmt::format("pitch {:5.1f}  roll {:6.1f}", h.pitch_deg(), h.roll_deg()),
            fmt::format("[{}] {}", tools::filter_name(h.filter()),
                        tools::heading_flags_text(h.status_flags()))};
  }
  Segments truth_line() const {
    if (!have_heading || !truth) return {};
    const auto t = truth->truth((dds::to_ns(h.stamp()) - t0) * 1e-9);
    return {fmt::format("  truth {:5.1f} true (magnetic {:5.1f})", t.heading_deg,
                        t.magnetic_heading_deg),
            fmt::format("pitch {:5.1f}  roll {:6.1f}", t.pitch_deg, t.roll_deg),
            fmt::format("error {:+6.2f} deg",
                        wrap180(h.magnetic_heading_deg() - t.magnetic_heading_deg)),
            fmt::format("(RMS since calibrated {:.2f})", rms())};
  }
  Segments status_line(const std::string& id, const ComponentStatus& st) const {
    std::string detail = st.detail().to_string();
    // The fusion's own summary names its latest heading, which is rarely the sample above.
    if (st.kind() == COMPONENT_FUSION && st.health() == HEALTH_OK && have_heading)
      detail = heading_text() + fmt::format(" at t={:.2f} s", (dds::to_ns(h.stamp()) - t0) * 1e-9);
    return {
        fmt::format("  {:<7} {:<10}", tools::health_name(st.health()), id.substr(0, id.find('-'))),
        detail};
  }
  std::vector<Segments> lines() const {
    std::vector<Segments> out{calibration_line(), heading_line()};
    if (auto t = truth_line(); !t.empty()) out.push_back(std::move(t));
    for (const auto& [id, st] : statuses) out.push_back(status_line(id, st));
    return out;
  }
};

std::vector<std::unique_ptr<DemoChild>> start_children(const DemoConfig& cfg,
                                                       const std::string& dir, std::int64_t t0) {
  const std::string exe = self_exe();
  auto base = [&](const char* sub) {
    std::vector<std::string> a{
        exe,           sub,    "--sensor-id", cfg.common.sensor_id,
        "--log-level", "info", "--domain",    std::to_string(cfg.common.domain),
        "--loopback"};
    // Each child takes its own identity (reader, calibrator, fusion) from the same material.
    if (!cfg.common.security.empty()) a.insert(a.end(), {"--security", cfg.common.security});
    return a;
  };
  std::vector<std::unique_ptr<DemoChild>> children;
  auto a = base("calibrator");
  a.insert(a.end(), {"--state", dir + "/calibrator.json", "--reset"});
  children.push_back(std::make_unique<DemoChild>("calibrator", a, dir + "/calibrator.log"));
  std::vector<std::string> where;
  for (double v : cfg.position) where.push_back(fmt::format("{}", v));
  auto f = base("fusion");
  f.insert(f.end(), {"--filter", cfg.filter, "--position"});
  f.insert(f.end(), where.begin(), where.end());
  children.push_back(std::make_unique<DemoChild>("fusion", f, dir + "/fusion.log"));
  auto r = base("reader");
  if (cfg.can.empty()) {
    r.insert(r.end(), {"--sim", "demo", "--sim-duration", std::to_string(cfg.sim_duration),
                       "--seed", std::to_string(cfg.seed), "--sim-start",
                       fmt::format("{:.9f}", t0 * 1e-9), "--sim-position"});
    r.insert(r.end(), where.begin(), where.end());
  } else {
    r.insert(r.end(), {"--can", cfg.can});
  }
  children.push_back(std::make_unique<DemoChild>("reader", r, dir + "/reader.log"));
  return children;
}

// Why a child stopped, from its log: its last error line, else its last line.
std::string last_words(const std::string& log) {
  std::ifstream in(log);
  std::string line, last, error;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    last = line;
    if (line.find("] [error] ") != std::string::npos) error = line;
  }
  return error.empty() ? last : error;
}

// True once the reader has ended; a calibrator or fusion that ended stops the demo. A child that
// failed is named with its reason (a reader that could not open its bus used to end the demo as
// "0 headings received", the cause only in its log).
bool check_children(std::vector<std::unique_ptr<DemoChild>>& children) {
  bool reader_done = false;
  for (auto& ch : children) {
    if (ch->process.running() || ch->reported) continue;
    ch->reported = true;
    const int status = ch->process.status().value_or(-1);
    if (ch->name == "reader") reader_done = true;
    if (ch->name == "reader" && status == 0) continue;  // the simulated drive or the log ended
    const std::string why = last_words(ch->log);
    std::fprintf(stderr, "\n%s exited with status %d%s%s; see %s\n", ch->name.c_str(), status,
                 why.empty() ? "" : ": ", why.c_str(), ch->log.c_str());
    component::request_shutdown();
  }
  return reader_done;
}

// The terminal's width in columns, or 0 when stdout is not a terminal (a pipe or a file).
int terminal_columns() {
  if (!isatty(STDOUT_FILENO)) return 0;
  winsize ws{};
  if (ioctl(STDOUT_FILENO, TIOCGWINSZ, &ws) == 0 && ws.ws_col > 0) return ws.ws_col;
  return 80;
}

// Folds segments into lines of at most `columns - 1` characters (continuations indented; a
// single segment longer than that is cut), so the cursor arithmetic of the redraw holds.
std::vector<std::string> fold(const std::vector<std::string>& segments, int columns) {
  const std::size_t width = columns > 20 ? static_cast<std::size_t>(columns - 1) : 79;
  std::vector<std::string> out;
  std::string line;
  for (const auto& s : segments) {
    if (!line.empty() && line.size() + 1 + s.size() > width) {
      out.push_back(line);
      line = "    ";
    }
    line += (line.empty() || line == "    " ? "" : " ") + s;
  }
  if (!line.empty()) out.push_back(line);
  for (auto& l : out) {
    if (l.size() > width) l.resize(width);
  }
  return out;
}

// Terminal: moves up over the previous block and rewrites it line by line, then clears what is
// left below (the block can shrink). Plain (pipe, file, --plain): a block of lines per second.
void draw(const std::vector<std::vector<std::string>>& blocks, bool plain, int& lines_drawn) {
  const int columns = plain ? 0 : terminal_columns();
  if (!plain && lines_drawn > 0) std::printf("\033[%dA\r", lines_drawn);
  int n = 0;
  for (const auto& segments : blocks) {
    if (plain) {
      std::string l;
      for (const auto& s : segments) l += (l.empty() ? "" : " ") + s;
      std::printf("%s\n", l.c_str());
      continue;
    }
    for (const auto& l : fold(segments, columns)) {
      std::printf("\033[2K%s\n", l.c_str());
      ++n;
    }
  }
  if (plain)
    std::printf("\n");
  else
    std::printf("\033[J");
  lines_drawn = n;
  std::fflush(stdout);
}

int run_demo(DemoConfig& cfg) {
  component::finalize(cfg.common, "demo");
  // Everything stays on this host: loopback UDP and shared memory only.
  cfg.common.domain = component::participant_config(cfg.common).domain_id;  // env applied
  setenv("ECOMPASS_LOOPBACK", "1", 1);
  setenv("ECOMPASS_DOMAIN", std::to_string(cfg.common.domain).c_str(), 1);
  cfg.common.loopback = true;
  const std::string dir =
      (std::filesystem::temp_directory_path() / ("ecompass-demo-" + std::to_string(getpid())))
          .string();
  const std::int64_t t0 = dds::wall_clock_ns() + 3'000'000'000LL;  // give discovery 3 s

  const auto field = field_at(cfg.position, "--position", t0);
  if (!field) {
    spdlog::error("{}", field.error());
    return kExitUsage;
  }
  std::filesystem::create_directories(dir);  // after the refusals: none leaves an empty folder
  // The simulator's truth, evaluated here from the same parameters as the reader's.
  std::optional<sim::SampleGenerator> truth;
  if (cfg.can.empty()) {
    sim::SimParams sp;
    sp.field = *field;
    sp.trajectory.scenario = sim::Scenario::kDemo;
    sp.trajectory.duration_s = cfg.sim_duration;
    sp.seed = cfg.seed;
    sp.start_ns = t0;
    truth.emplace(sp);
  }
  DemoView view;
  view.sensor = cfg.common.sensor_id;
  view.t0 = t0;
  view.truth = truth ? &*truth : nullptr;
  dds::Subscriptions subs;
  dds::Participant p(component::participant_config(cfg.common));
  auto binding = subs.bind();
  subs.add(p, dds::specs::kHeading, [&](const Heading& h) { view.on_heading(h); });
  subs.add(p, dds::specs::kCalibrationMag, [&](const MagCalibration& c) {
    if (c.sensor_id().to_string() == view.sensor) view.cal = c, view.have_cal = true;
  });
  subs.add(p, dds::specs::kStatus,
           [&](const ComponentStatus& s) { view.statuses[s.component_id().to_string()] = s; });

  auto children = start_children(cfg, dir, t0);
  // A pipe or a file gets plain lines: no cursor movement, no escape codes.
  const bool plain = cfg.plain || !isatty(STDOUT_FILENO);
  const std::vector<std::string> intro{
      "eCompass demo:",
      cfg.can.empty() ? "simulated module (calibration tumble, then a drive)" : cfg.can,
      "-> calibrator -> fusion,",
      "separate processes on loopback",
      fmt::format("(domain {}).", cfg.common.domain),
      fmt::format("Logs in {}.", dir),
      "Ctrl-C stops."};
  for (const auto& l : fold(intro, plain ? 100000 : terminal_columns()))
    std::printf("%s\n", l.c_str());
  component::RunBound bound(cfg.common);
  int lines_drawn = 0;
  for (bool reader_done = false; !bound.done(0) && !reader_done;) {
    component::wait_for_shutdown(std::chrono::milliseconds(plain ? 1000 : 200));
    reader_done = check_children(children);
    std::lock_guard<std::mutex> lock(subs.mutex());
    draw(view.lines(), plain, lines_drawn);
  }
  binding.unbind();
  // SIGINT, as Ctrl-C in a terminal would send: each component flushes its state and stops.
  for (auto it = children.rbegin(); it != children.rend(); ++it)
    (*it)->process.stop(std::chrono::seconds(5), SIGINT);
  std::printf("\ndemo finished: %llu headings received",
              static_cast<unsigned long long>(view.headings));
  if (view.err_n)
    std::printf(", heading RMS error against the truth after calibration %.2f deg (%llu samples)",
                view.rms(), static_cast<unsigned long long>(view.err_n));
  std::printf("\n");
  const int status = view.headings > 0 ? kExitOk : kExitFailure;
  p.set_exit_status(status);
  return status;
}

}  // namespace

void add_demo_command(CLI::App& app, Command& command) {
  auto cfg = std::make_shared<DemoConfig>();
  auto* sub = app.add_subcommand(
      "demo", "Run simulator, reader, calibrator and fusion on loopback and show the heading live");
  component::add_common_options(*sub, cfg->common);
  // The demo always keeps its traffic on this host (run_demo): --print-config shows so, and a
  // `loopback: false` (a config file shared with the components) is refused, not ignored.
  sub->get_option("--loopback")
      ->default_str("true")
      ->description("Always on for the demo: all DDS traffic stays on this host");
  sub->add_option("--can", cfg->can, "Read this SocketCAN interface instead of the simulator");
  sub->add_option("--sim-duration", cfg->sim_duration, "Length of the simulated motion, s")
      ->check(component::finite_in(1, 604800, "s"))
      ->capture_default_str();
  sub->add_option("--seed", cfg->seed, "Simulator seed")
      ->capture_default_str()
      ->check(component::unsigned_64());
  sub->add_option("--filter", cfg->filter, "kf | ekf | ukf")
      ->check(CLI::IsMember({"kf", "ekf", "ukf"}))
      ->capture_default_str();
  sub->add_flag("--plain", cfg->plain,
                "No in-place redraw: a block of lines per second (the default when stdout is "
                "not a terminal)");
  component::add_position_option(
      *sub, "--position", cfg->position,
      "LAT LON [HEIGHT_M] of the drive (spaces or commas): the simulated field and the fusion's "
      "declination (World Magnetic Model)",
      2);
  sub->callback([cfg, sub, &command] {
    command.run = [cfg] { return run_demo(*cfg); };
    // --print-config refuses the position the run would (its range; the field needs the model).
    command.check = [cfg, sub]() -> Expected<void> {
      // Its calibrator names a state file after the id, and refuses one that cannot name a
      // file: the demo then showed "0 headings" with no reason.
      if (!dds::file_safe_sensor_id(cfg->common.sensor_id))
        return Unexpected("--sensor-id '" + cfg->common.sensor_id +
                          "': " + dds::kFileSafeSensorIdRule);
      if (sub->get_option("--loopback")->count() > 0 && !cfg->common.loopback)
        return Unexpected("--loopback: the demo always runs on loopback; false is not an option");
      if (auto where = position_from(cfg->position, "--position"); !where)
        return Unexpected(where.error());
      return {};
    };
  });
}

}  // namespace ecompass::cli
