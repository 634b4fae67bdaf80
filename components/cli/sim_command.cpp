// `ecompass sim`: the simulated reference sensor module. Frames go to a candump log or, paced by
// the wall clock, onto a SocketCAN interface; the ground truth goes to a CSV beside them.
//
//   ecompass sim --scenario tumble|turntable|drive|demo|static|vehicle --duration S --seed N
//                (--output FILE.log | --can IFACE) [--truth FILE.csv] [--fd]
//                [--accel-rate HZ --gyro-rate HZ --mag-rate HZ] [--field-ut F --dip-deg I
//                --declination-deg D | --position LAT LON [H] [--year Y]] [--hard-iron X,Y,Z]
//                [--soft-iron A,B,...,I] [--ideal] ...
//
// --position takes strength, dip and declination from the World Magnetic Model (fusion's
// WorldMagneticModel, deploy/wmm/) at that place and --year (default: the year of --start-time,
// or today).
//
// Truth CSV, one row per sample instant (the stamps of the frames, so it lines up with
// `ecompass decode` output): t_s (s since the first frame, as `ecompass decode` counts),
// t_epoch_s (the frames' stamp, s since the epoch, as `decode --absolute-time`: --start-time,
// default 0 for a log; for --can the wall-clock time each frame went onto the bus),
// qw,qx,qy,qz (body FRD -> NED), heading_deg (true), mag_heading_deg, pitch_deg, roll_deg,
// field_n_ut,field_e_ut,field_d_ut (Earth field, NED),
// true_acc_* (m/s^2), true_gyr_* (rad/s), true_mag_* (uT): error-free body-frame values
// (true_mag includes any --disturbance), dist_n_ut,dist_e_ut,dist_d_ut (the disturbance, NED).
// With --can, SIGINT/SIGTERM end the run early; the truth up to then is still written. Writing
// a log, they end it without replacing either output (the temporary files are removed).
#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "atomic_file.hpp"
#include "commands.hpp"
#include "csv_table.hpp"
#include "ecompass/component/option_checks.hpp"
#include "ecompass/component/shutdown.hpp"
#include "ecompass/dds/time.hpp"
#include "ecompass/decimal_number.hpp"
#include "ecompass/sim/frame_generator.hpp"
#include "ecompass/sim/pacer.hpp"
#include "ecompass/transport/candump.hpp"
#include "ecompass/transport/dbc.hpp"
#include "ecompass/transport/mapping.hpp"
#include "ecompass/transport/socketcan.hpp"
#include "sim_field.hpp"
#include "time_text.hpp"

namespace ecompass::cli {
namespace {

struct SimConfig {
  std::string scenario = "demo";
  double duration_s = 60.0;
  std::uint64_t seed = 1;
  std::string output, can, truth;
  bool fd = false;
  std::string dbc, mapping;
  std::string interface_name = "can0";
  sim::SampleRateOptions rates;
  std::optional<double> field_ut, dip_deg, declination_deg;
  std::vector<double> position;  // LAT LON [HEIGHT_M]
  std::optional<double> year;
  double heading_deg = 0.0;
  std::optional<double> pitch_deg, roll_deg;
  std::optional<double> rate_deg_s;
  double vibration = 1.0;
  double demo_tumble_s = 35.0;
  std::string hard_iron, soft_iron;
  std::vector<std::string> disturbances;
  bool ideal = false;
  std::string start_time;  // seconds since the epoch, parsed exactly (README, "Time rules")
  double speed = 1.0;
  bool quiet = false;
};

int fail(const std::string& message, int code = kExitFailure) {
  return report_failure("sim", message, code);
}

// "a,b,c" -> exactly `n` finite numbers, or an error naming the option.
Expected<std::vector<double>> parse_numbers(const std::string& text, std::size_t n,
                                            const char* option) {
  std::vector<double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const auto v = parse_decimal(item);
    if (!v) return Unexpected(std::string(option) + ": " + v.error());
    out.push_back(*v);
  }
  if (out.size() != n)
    return Unexpected(std::string(option) + ": expected " + std::to_string(n) +
                      " comma-separated numbers, got " + std::to_string(out.size()));
  return out;
}

// The trajectory, the field by numbers and the sensors' rates: what needs no parsing.
Expected<sim::SimParams> base_params(const SimConfig& cfg) {
  sim::SimParams p;
  const auto scenario = sim::parse_scenario(cfg.scenario);
  if (!scenario) {
    std::string names;
    for (const auto& n : sim::scenario_names()) names += (names.empty() ? "" : ", ") + n;
    return Unexpected("--scenario: unknown scenario '" + cfg.scenario + "' (one of " + names + ")");
  }
  p.trajectory.scenario = *scenario;
  p.trajectory.duration_s = cfg.duration_s;
  p.trajectory.initial_heading_deg = cfg.heading_deg;
  if (cfg.pitch_deg)
    p.trajectory.static_pitch_deg = p.trajectory.turntable_pitch_deg = *cfg.pitch_deg;
  if (cfg.roll_deg) p.trajectory.static_roll_deg = p.trajectory.turntable_roll_deg = *cfg.roll_deg;
  if (cfg.rate_deg_s) p.trajectory.turntable_rate_deg_s = *cfg.rate_deg_s;
  p.trajectory.vibration_scale = cfg.vibration;
  p.trajectory.demo_tumble_s = cfg.demo_tumble_s;
  p.field = {cfg.field_ut.value_or(50.0), cfg.dip_deg.value_or(60.0),
             cfg.declination_deg.value_or(0.0)};
  sim::set_sample_rates(p, cfg.rates, cfg.fd);
  p.sensor_errors = !cfg.ideal;
  p.seed = cfg.seed;
  return p;
}

// --hard-iron and --soft-iron.
Expected<void> apply_iron(const SimConfig& cfg, sim::SimParams& p) {
  // --ideal takes every sensor error away, iron included: asking for both is asking for iron
  // that would not be there.
  if (cfg.ideal && (!cfg.hard_iron.empty() || !cfg.soft_iron.empty()))
    return Unexpected(
        "--ideal simulates no hard or soft iron: drop --ideal or --hard-iron/--soft-iron");
  if (!cfg.hard_iron.empty()) {
    const auto v = parse_numbers(cfg.hard_iron, 3, "--hard-iron");
    if (!v) return Unexpected(v.error());
    p.hard_iron_ut = Eigen::Vector3d((*v)[0], (*v)[1], (*v)[2]);
    if (p.hard_iron_ut.cwiseAbs().maxCoeff() > 10000.0)
      return Unexpected("--hard-iron: each component within +-10000 uT");
  }
  if (!cfg.soft_iron.empty()) {
    const auto v = parse_numbers(cfg.soft_iron, 9, "--soft-iron");
    if (!v) return Unexpected(v.error());
    for (int i = 0; i < 9; ++i) p.soft_iron(i / 3, i % 3) = (*v)[static_cast<std::size_t>(i)];
    // A sensor's soft iron scales and shears; it does not mirror the field (det <= 0) or blow it
    // up.
    if (!(p.soft_iron.determinant() > 1e-3) || p.soft_iron.cwiseAbs().maxCoeff() > 100.0)
      return Unexpected(
          "--soft-iron: entries within +-100 and a positive determinant (no reflection), got "
          "det " +
          std::to_string(p.soft_iron.determinant()));
  }
  return {};
}

// Each --disturbance START,DURATION,BX,BY,BZ.
Expected<void> apply_disturbances(const SimConfig& cfg, sim::SimParams& p) {
  for (const auto& text : cfg.disturbances) {
    const auto v = parse_numbers(text, 5, "--disturbance");
    if (!v) return Unexpected(v.error());
    if (!((*v)[1] > 0.0) || (*v)[0] < 0.0 || (*v)[1] > 1e6 ||
        Eigen::Vector3d((*v)[2], (*v)[3], (*v)[4]).cwiseAbs().maxCoeff() > 10000.0)
      return Unexpected("--disturbance " + excerpt(text) +
                        ": start >= 0 s, duration in (0, 1e6] s, field within +-10000 uT");
    // One that starts after the last sample would change nothing: a mistyped start, not a wish.
    if ((*v)[0] >= cfg.duration_s)
      return Unexpected("--disturbance " + excerpt(text) +
                        ": starts at or after the end of the run (--duration " +
                        excerpt(std::to_string(cfg.duration_s)) + " s)");
    p.disturbances.push_back({(*v)[0], (*v)[1], Eigen::Vector3d((*v)[2], (*v)[3], (*v)[4])});
  }
  return {};
}

// --start-time (a live bus without it: now), then --position's field at that time (or now).
Expected<void> apply_time_and_position(const SimConfig& cfg, sim::SimParams& p) {
  if (!cfg.start_time.empty()) {
    const auto start = parse_seconds_ns(cfg.start_time);
    if (!start) return Unexpected(time_refusal("--start-time", cfg.start_time));
    p.start_ns = *start;
  } else if (!cfg.can.empty()) {
    p.start_ns = dds::wall_clock_ns();
  }
  if (cfg.year && cfg.position.empty())
    return Unexpected(
        "--year dates the field model at --position: give --position too (--field-ut, --dip-deg "
        "and --declination-deg do not depend on the date)");
  if (!cfg.position.empty()) {
    if (cfg.field_ut || cfg.dip_deg || cfg.declination_deg)
      return Unexpected(
          "--position gives the field: do not combine it with --field-ut/--dip-deg/"
          "--declination-deg");
    const auto where = position_from(cfg.position, "--position");
    if (!where) return Unexpected(where.error());
    const std::int64_t when_ns =
        (!cfg.start_time.empty() || !cfg.can.empty()) ? p.start_ns : dds::wall_clock_ns();
    const auto field = field_at(*where, when_ns, cfg.year);
    if (!field) return Unexpected((cfg.year ? "--" : "") + field.error());
    p.field = *field;
  }
  // The last frame's stamp must still be a valid time (README, "Time rules").
  if (p.start_ns > kLatestStampNs - static_cast<std::int64_t>(cfg.duration_s * 1e9))
    return Unexpected(
        "--start-time + --duration: the run would end after 2100-01-01 (the latest valid stamp)");
  return {};
}

Expected<sim::SimParams> make_params(const SimConfig& cfg) {
  auto p = base_params(cfg);
  if (!p) return p;
  for (auto apply : {apply_iron, apply_disturbances, apply_time_and_position}) {
    if (auto applied = apply(cfg, *p); !applied) return Unexpected(applied.error());
  }
  return p;
}

// Truth CSV, one row per sample instant, formatted as the run goes.
namespace truth_csv {

const std::vector<std::string>& header() {
  static const std::vector<std::string> h = {
      "t_s",         "t_epoch_s",       "qw",         "qx",         "qy",         "qz",
      "heading_deg", "mag_heading_deg", "pitch_deg",  "roll_deg",   "field_n_ut", "field_e_ut",
      "field_d_ut",  "true_acc_x",      "true_acc_y", "true_acc_z", "true_gyr_x", "true_gyr_y",
      "true_gyr_z",  "true_mag_x",      "true_mag_y", "true_mag_z", "dist_n_ut",  "dist_e_ut",
      "dist_d_ut"};
  return h;
}

// Appends the row of `t` to `out`. t_s and t_epoch_s are written exactly from nanoseconds;
// `epoch_shift_ns` is added to t_epoch_s (see SimRun::truth_shift_ns).
void append_row(std::string& out, const sim::TruthSample& t, std::int64_t epoch_shift_ns) {
  const auto& q = t.motion.q_nb;
  const double values[] = {q.w(),
                           q.x(),
                           q.y(),
                           q.z(),
                           t.heading_deg,
                           t.magnetic_heading_deg,
                           t.pitch_deg,
                           t.roll_deg,
                           t.field_ned.x(),
                           t.field_ned.y(),
                           t.field_ned.z(),
                           t.specific_force_body.x(),
                           t.specific_force_body.y(),
                           t.specific_force_body.z(),
                           t.motion.omega_b.x(),
                           t.motion.omega_b.y(),
                           t.motion.omega_b.z(),
                           t.field_body.x(),
                           t.field_body.y(),
                           t.field_body.z(),
                           t.disturbance_ned.x(),
                           t.disturbance_ned.y(),
                           t.disturbance_ned.z()};
  out += format_seconds_ns(std::llround(t.t_s * 1e9));
  out += ',';
  out += format_seconds_ns(t.stamp_ns + epoch_shift_ns);
  for (const double v : values) {
    out += ',';
    append_csv_cell(out, v, 16);
  }
  out += '\n';
}

}  // namespace truth_csv

// The frame generator of the run's DBC and mapping (the reference module's by default).
Expected<sim::FrameGenerator> make_generator(const SimConfig& cfg, const sim::SimParams& params) {
  const std::string dbc = cfg.dbc.empty() ? sim::reference_dbc_path(cfg.fd) : cfg.dbc;
  const std::string mapping =
      cfg.mapping.empty() ? sim::reference_mapping_path(cfg.fd) : cfg.mapping;
  try {
    // Loaded here rather than by create_from_files so that what the DBC parser skipped is said,
    // as `decode` and `reader` say it: a message it skipped is one the run will not send.
    const auto db = transport::load_dbc(dbc);
    if (!db) return Unexpected(db.error());
    for (const auto& w : db->skipped_warnings())
      std::fprintf(stderr, "ecompass sim: warning: %s\n", w.c_str());
    const auto map = transport::load_mapping(mapping);
    if (!map) return Unexpected(map.error());
    auto created = sim::FrameGenerator::create(params, *db, *map);
    if (!created) return Unexpected(mapping + " with " + dbc + ": " + created.error());
    return created;
  } catch (const std::exception& e) {
    return Unexpected(e.what());
  }
}

// The live interface's sender with --can; none for a log.
Expected<std::optional<transport::SocketCanSender>> open_sender(const SimConfig& cfg) {
  if (cfg.can.empty()) return std::optional<transport::SocketCanSender>();
  transport::SenderOptions options;
  options.interface = cfg.can;
  options.fd_frames = cfg.fd;
  auto sender = transport::SocketCanSender::open(options);
  if (!sender) return Unexpected("--can " + cfg.can + ": " + sender.error());
  return std::optional<transport::SocketCanSender>(std::move(*sender));
}

// What a run emitted: frames to the log or the bus, and the truth of each instant. The log and
// the truth are streamed into temporary files beside their targets (OutputFiles) and renamed
// over them when the run ends, so a failed run replaces nothing and a run of any length holds
// at most a few MiB (a week at the default rates with --truth is about 50 GB on disk).
struct SimRun {
  OutputFiles files;
  std::optional<std::size_t> log_file, truth_file;
  std::ostringstream log;  // candump text not yet written to log_file
  std::string truth;       // truth rows not yet written to truth_file
  std::size_t truth_rows = 0;
  std::uint64_t frames = 0, fd_frames = 0, send_failures = 0;
  std::int64_t worst_late_ns = 0;
  // Live (--can) without --start-time: the stamps were planned from the wall clock before the
  // DBC, mapping and socket were ready, and the pacer sends the first frame only then (0.5 s later
  // in a TCG-emulated VM, measured). The truth's t_epoch_s is moved to when the first frame
  // actually went onto the bus, so it lines up with receivers' kernel timestamps instead of
  // leading them.
  std::int64_t truth_shift_ns = 0;
  bool interrupted = false;
  std::string write_error;  // the run was stopped: an output could not be written
};

// Opens the outputs before the run, so a missing folder is found before a live run, not after.
Expected<void> open_outputs(const SimConfig& cfg, SimRun& run) {
  if (!cfg.output.empty()) {
    auto opened = run.files.stream(cfg.output);
    if (!opened) return Unexpected(opened.error());
    run.log_file = *opened;
  }
  if (!cfg.truth.empty()) {
    auto opened = run.files.stream(cfg.truth);
    if (!opened) return Unexpected(opened.error());
    run.truth_file = *opened;
    append_csv_header(run.truth, truth_csv::header());
  }
  return {};
}

// Writes what is held once it passes `at_least` bytes; false (run.write_error set) on failure.
bool write_held(SimRun& run, std::size_t at_least) {
  Expected<void> written;
  if (run.log_file && static_cast<std::size_t>(run.log.tellp()) >= at_least) {
    if (!run.log) {
      run.write_error = "cannot format the log";
      return false;
    }
    written = run.files.append(*run.log_file, run.log.str());
    run.log.str("");
  }
  if (written && run.truth_file && run.truth.size() >= at_least) {
    written = run.files.append(*run.truth_file, run.truth);
    run.truth.clear();
  }
  if (!written) run.write_error = written.error();
  return static_cast<bool>(written);
}

// One frame onto the bus at its due time; the first failure is reported, all are counted.
void send_paced(const SimConfig& cfg, const sim::SimFrame& f, transport::SocketCanSender& sender,
                sim::Pacer& pacer, SimRun& run) {
  run.worst_late_ns =
      std::max<std::int64_t>(run.worst_late_ns, pacer.wait_until_due(f.frame.stamp_ns).count());
  if (run.frames == 0 && cfg.start_time.empty())
    run.truth_shift_ns = dds::wall_clock_ns() - f.frame.stamp_ns;
  const auto sent = sender.send(f.frame);
  if (sent.status != transport::SendStatus::kOk && ++run.send_failures == 1) {
    std::fprintf(stderr, "ecompass sim: send on %s failed: %s (%s)\n", cfg.can.c_str(),
                 transport::to_string(sent.status), sent.error.c_str());
  }
}

// Every frame of the scenario, to the bus (paced) or the log; the truth at each new instant
// (after its first frame went out: the live shift of t_epoch_s is known from then on).
void emit_frames(const SimConfig& cfg, sim::FrameGenerator& gen,
                 std::optional<transport::SocketCanSender>& sender, SimRun& run) {
  constexpr std::size_t kWriteBytes = std::size_t{1} << 20;
  transport::CandumpWriter writer(run.log);
  sim::Pacer pacer(cfg.speed);
  std::optional<std::int64_t> last_stamp;
  while (auto f = gen.next_frame()) {
    if (component::shutdown_requested()) {
      run.interrupted = true;
      break;
    }
    const bool new_instant = !last_stamp || f->frame.stamp_ns != *last_stamp;
    last_stamp = f->frame.stamp_ns;
    if (sender)
      send_paced(cfg, *f, *sender, pacer, run);
    else
      writer.write(f->frame, cfg.interface_name);
    if (new_instant && run.truth_file) {
      truth_csv::append_row(run.truth, gen.truth(f->samples.front().t_s), run.truth_shift_ns);
      ++run.truth_rows;
    }
    run.fd_frames += f->frame.fd ? 1 : 0;
    if (++run.frames % 1024 == 0 && !write_held(run, kWriteBytes)) return;
  }
  write_held(run, 0);
}

void print_summary(const SimConfig& cfg, const sim::SimParams& params, const SimRun& run,
                   bool live) {
  std::printf("ecompass sim: field %.2f uT, dip %.2f deg, declination %.2f deg\n",
              params.field.strength_ut, params.field.dip_deg, params.field.declination_deg);
  std::printf("ecompass sim: %s, %.3f s, seed %llu: %llu frames (%s) to %s", cfg.scenario.c_str(),
              cfg.duration_s, static_cast<unsigned long long>(cfg.seed),
              static_cast<unsigned long long>(run.frames),
              // From the frames: a --dbc of FD messages makes FD frames without --fd.
              run.fd_frames == 0            ? "classic CAN"
              : run.fd_frames == run.frames ? "CAN FD"
                                            : "classic CAN and CAN FD",
              cfg.output.empty() ? cfg.can.c_str() : cfg.output.c_str());
  if (!cfg.truth.empty()) std::printf(", %zu truth rows to %s", run.truth_rows, cfg.truth.c_str());
  if (live) {
    std::printf(", %llu send failures, worst lateness %.3f ms",
                static_cast<unsigned long long>(run.send_failures),
                static_cast<double>(run.worst_late_ns) * 1e-6);
  }
  if (run.interrupted) std::printf(" (interrupted)");
  std::printf("\n");
}

int run_sim(const SimConfig& cfg) {
  if (cfg.output.empty() == cfg.can.empty()) {
    return fail("give exactly one of --output FILE.log or --can IFACE", kExitUsage);
  }
  if (!(cfg.speed > 0.0)) return fail("--speed must be > 0", kExitUsage);
  if (const std::string bad = transport::candump_interface_error(cfg.interface_name); !bad.empty())
    return fail("--interface-name: " + bad, kExitUsage);
  if (cfg.speed != 1.0 && cfg.can.empty())
    return fail("--speed paces a live bus (--can); a log (--output) is written at once",
                kExitUsage);
  const auto params = make_params(cfg);
  if (!params) return fail(params.error(), kExitUsage);  // an option's value
  auto gen = make_generator(cfg, *params);
  if (!gen) return fail(gen.error());
  auto sender = open_sender(cfg);
  if (!sender) return fail(sender.error());
  // Ctrl-C / SIGTERM end a live run early, and the truth up to then is still written; they end
  // a log's run without replacing anything (the temporary files are removed).
  component::install_shutdown_handlers();

  SimRun run;
  if (auto opened = open_outputs(cfg, run); !opened) return fail(opened.error());
  emit_frames(cfg, *gen, *sender, run);
  if (!run.write_error.empty()) return fail(run.write_error);
  if (run.interrupted && !*sender) return fail("interrupted: " + cfg.output + " not written");
  if (auto written = run.files.commit(); !written) return fail(written.error());
  if (const std::uint64_t clipped = gen->values_out_of_range(); clipped > 0) {
    // A sensor past its range is a fair simulation, but not one to run unawares: the decoder
    // flags those out_of_range, a raw field that cannot hold a value gets its limit, and --truth
    // keeps the values as simulated.
    std::fprintf(stderr,
                 "ecompass sim: warning: %llu sensor values lay beyond their DBC signal's range "
                 "(sent as they are, decoded as out_of_range) or beyond what its raw field holds "
                 "(sent at the field's limit); --truth has the simulated values: lower "
                 "--hard-iron/--soft-iron/--field-ut or widen the DBC\n",
                 static_cast<unsigned long long>(clipped));
  }
  if (!cfg.quiet) print_summary(cfg, *params, run, sender->has_value());
  return run.send_failures == 0 ? kExitOk : kExitFailure;
}

}  // namespace

// The simulated world: the earth's field, the motion's scenario options and the sensor's iron.
void add_sim_world_options(CLI::App* sub, SimConfig* cfg) {
  sub->add_option("--field-ut", cfg->field_ut, "Earth field strength, uT (default 50)")
      ->check(component::finite_in(1, 1000, "uT"));
  sub->add_option("--dip-deg", cfg->dip_deg, "Inclination, deg, positive down (default 60)")
      ->check(component::finite_in(-90, 90, "deg"));
  sub->add_option("--declination-deg", cfg->declination_deg,
                  "Declination, deg, positive east (default 0)")
      ->check(component::finite_in(-180, 180, "deg"));
  component::add_position_option(
      *sub, "--position", cfg->position,
      "LAT LON [HEIGHT_M] (spaces or commas): field from the World Magnetic Model instead", 2);
  sub->add_option("--year", cfg->year, "Decimal year for --position (default: start time or now)")
      ->check(component::finite_in(1900, 2100));
  sub->add_option("--heading-deg", cfg->heading_deg, "True heading at the start, deg")
      ->check(component::finite_in(-360, 360, "deg"))
      ->capture_default_str();
  sub->add_option("--pitch-deg", cfg->pitch_deg, "Tilt of static/turntable: pitch, deg")
      ->check(component::finite_in(-90, 90, "deg"));
  sub->add_option("--roll-deg", cfg->roll_deg, "Tilt of static/turntable: roll, deg")
      ->check(component::finite_in(-180, 180, "deg"));
  sub->add_option("--rate-deg-s", cfg->rate_deg_s, "Turntable rate, deg/s (default 20)")
      ->check(component::finite_in(-3600, 3600, "deg/s"));
  sub->add_option("--vibration", cfg->vibration, "Drive vibration scale (0: none)")
      ->check(component::finite_in(0, 100))
      ->capture_default_str();
  sub->add_option("--demo-tumble", cfg->demo_tumble_s, "Demo: tumble length before the drive, s")
      ->check(component::finite_in(0, 3600, "s"))
      ->capture_default_str();
  sub->add_option("--hard-iron", cfg->hard_iron, "Hard iron X,Y,Z, uT (default 18,-9.5,31)");
  sub->add_option("--soft-iron", cfg->soft_iron,
                  "Soft-iron matrix, 9 values row-major (measured = S * field + hard iron)");
  sub->add_option("--disturbance", cfg->disturbances,
                  "START_S,DURATION_S,N,E,D: transient field (uT, NED) added with a raised-cosine "
                  "envelope; repeatable")
      ->take_all();
}

void add_sim_command(CLI::App& app, Command& command) {
  auto cfg = std::make_shared<SimConfig>();
  CLI::App* sub = app.add_subcommand(
      "sim",
      "Simulate the reference sensor module: CAN frames to a candump log or a SocketCAN "
      "interface, ground truth to CSV");
  std::string names;
  for (const auto& n : sim::scenario_names()) names += (names.empty() ? "" : "|") + n;
  sub->add_option("--scenario", cfg->scenario,
                  "Trajectory: " + names + " (demo: calibration tumble, then a drive)")
      ->capture_default_str();
  sub->add_option("--duration", cfg->duration_s, "Length, s")
      ->check(component::finite_in(0.001, 604800, "s"))
      ->capture_default_str();
  sub->add_option("--seed", cfg->seed, "Noise seed (same seed, same output)")
      ->check(component::unsigned_64())
      ->capture_default_str();
  auto* out = sub->add_option("--output", cfg->output, "candump log to write (-l format)");
  auto* can = sub->add_option("--can", cfg->can, "SocketCAN interface to send onto, paced live");
  out->excludes(can);
  sub->add_option("--truth", cfg->truth, "Ground-truth CSV to write");
  sub->add_flag("--fd", cfg->fd, "CAN FD variant (one 64-byte frame with all three sensors)");
  sub->add_option("--dbc", cfg->dbc,
                  "DBC file (default: the reference module's, in share/ecompass/can beside the "
                  "binary or deploy/can)");
  sub->add_option("--mapping", cfg->mapping, "Mapping YAML (default: the reference module's)");
  sub->add_option("--interface-name", cfg->interface_name, "Interface name written in the log")
      ->capture_default_str();
  sub->add_option("--accel-rate", cfg->rates.accel_hz, "Accelerometer rate, Hz (default 200)")
      ->check(component::finite_in(1, 10000, "Hz"));
  sub->add_option("--gyro-rate", cfg->rates.gyro_hz, "Gyroscope rate, Hz (default: accel rate)")
      ->check(component::finite_in(1, 10000, "Hz"));
  sub->add_option("--mag-rate", cfg->rates.mag_hz,
                  "Magnetometer rate, Hz (default 100; FD: accel rate)")
      ->check(component::finite_in(1, 10000, "Hz"));
  add_sim_world_options(sub, cfg.get());
  sub->add_flag("--ideal", cfg->ideal, "No sensor errors: no noise, bias, hard or soft iron");
  sub->add_option(
      "--start-time", cfg->start_time,
      "Stamp of t = 0, s since the epoch, 0 to 4102444800 (default: 0 for --output, now "
      "for --can)");
  sub->add_option("--speed", cfg->speed, "Live pacing: 2 = twice real time")
      ->check(component::finite_in(0.001, 1000))
      ->capture_default_str();
  sub->add_flag("--quiet", cfg->quiet, "No summary line");
  sub->callback([cfg, &command] { command.run = [cfg] { return run_sim(*cfg); }; });
}

}  // namespace ecompass::cli
