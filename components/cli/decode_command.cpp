// `ecompass decode`: a candump log -> the CSV that `ecompass calibrate` and `ecompass fuse` read.
//
//   ecompass decode --input FILE.log --output FILE.csv [--fd | --dbc F --mapping F] [--window-ms W]
//                   [--interface can0] [--sensor-id N] [--absolute-time]
//
// Output columns: t_s,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z,mag_x,mag_y,mag_z in the body frame
// (m/s^2 specific force, rad/s, uT). One row per time step: samples whose stamps lie within
// --window-ms of the row's first sample share a row (one sample per sensor kind); a sensor with no
// sample in that step leaves its cells empty. t_s is seconds since the first frame of the log
// (printed on stderr), or since the epoch with --absolute-time.
// Malformed log lines are reported with their line number and skipped; decoder counters (unknown
// ids, short DLC, CRC/counter rejects, out-of-range) are printed. Exit 0 when rows were written,
// 1 on a fatal error or when no sample could be decoded.
#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "commands.hpp"
#include "csv_table.hpp"
#include "ecompass/component/option_checks.hpp"
#include "ecompass/decimal_number.hpp"
#include "ecompass/sim/frame_generator.hpp"
#include "ecompass/transport/candump.hpp"
#include "ecompass/transport/dbc.hpp"
#include "ecompass/transport/mapping.hpp"
#include "ecompass/transport/sample_decoder.hpp"

namespace ecompass::cli {
namespace {

namespace tr = ecompass::transport;

struct DecodeConfig {
  std::string input;
  std::string output;
  std::string dbc;
  std::string mapping;
  double window_ms = 1.0;
  std::string interface;
  long long sensor_id = -1;
  bool absolute_time = false;
  bool strict_dbc = false;
  bool fd = false;  // the reference module's CAN FD variant
};

int fail(const std::string& message, int code = kExitFailure) {
  return report_failure("decode", message, code);
}

// The decoder of --dbc and --mapping (the reference module's by default), once the options are
// sane and no output would overwrite an input.
Expected<tr::SampleDecoder> make_decoder(const DecodeConfig& cfg) {
  const std::string dbc_path = cfg.dbc.empty() ? sim::reference_dbc_path(cfg.fd) : cfg.dbc;
  const std::string map_path =
      cfg.mapping.empty() ? sim::reference_mapping_path(cfg.fd) : cfg.mapping;
  if (cfg.window_ms < 0 || !std::isfinite(cfg.window_ms))
    return Unexpected("--window-ms must be >= 0");
  for (const auto& [path, option] : {std::pair{cfg.input, "--input"}, std::pair{dbc_path, "--dbc"},
                                     std::pair{map_path, "--mapping"}}) {
    if (auto e = check_not_same_file(path, option, cfg.output, "--output"); !e)
      return Unexpected(e.error());
  }
  const auto dbc = tr::load_dbc(dbc_path, tr::DbcParseOptions{cfg.strict_dbc});
  if (!dbc) return Unexpected(dbc.error());
  for (const auto& w : dbc->skipped_warnings())
    std::fprintf(stderr, "ecompass decode: warning: %s\n", w.c_str());
  const auto mapping = tr::load_mapping(map_path);
  if (!mapping) return Unexpected(mapping.error());
  auto created = tr::SampleDecoder::create(*dbc, *mapping);
  if (!created) return Unexpected(map_path + ": " + created.error());
  return *std::move(created);
}

// What the log gave: its samples in time order (of --sensor-id only, when given) and what the
// summary reports.
struct DecodedLog {
  std::vector<tr::SensorSample> samples;
  std::optional<std::int64_t> first_stamp;
  std::size_t records = 0, malformed = 0, other_interface = 0;
  std::size_t fd_records = 0;  // CAN FD frames among the records (for the hint when none decoded)
  std::set<std::string> interfaces;  // of the records that gave samples
  // Per mapped CAN id (id | extended << 31): frames seen, frames decoded, the first refusal.
  struct IdTally {
    std::uint64_t frames = 0, decoded = 0;
    tr::FrameVerdict first_refusal = tr::FrameVerdict::kDecoded;
  };
  std::map<std::uint32_t, IdTally> mapped_ids;
  // The CSV has no flags column: the first line of a sample flagged out of range (outside its
  // DBC signal's [min|max]) or saturated (the sensor's own report), for a warning naming it.
  std::size_t first_out_of_range_line = 0, first_saturated_line = 0;
};

// A mapped message none of whose frames decoded (a wrong data_id fails every CRC, a counter
// mapped to a constant signal repeats) is an error: the CSV would lack that sensor's columns with
// exit 0. One that lost more than a tenth of its frames is warned about.
Expected<void> check_mapped_ids(const DecodedLog& log) {
  for (const auto& [key, t] : log.mapped_ids) {
    const std::string id = fmt::format("CAN id 0x{:X}{}", key & 0x7FFFFFFFu,
                                       (key & 0x80000000u) != 0 ? " (29-bit)" : "");
    if (t.decoded == 0)
      return Unexpected(fmt::format(
          "{}: none of its {} frames decoded (the first refused: {}); check the mapping's "
          "data_id, counter and signals against the DBC",
          id, t.frames, tr::to_string(t.first_refusal)));
    if (t.frames - t.decoded > t.frames / 10)
      std::fprintf(stderr,
                   "ecompass decode: warning: %s: %llu of %llu frames refused (first: %s)\n",
                   id.c_str(), static_cast<unsigned long long>(t.frames - t.decoded),
                   static_cast<unsigned long long>(t.frames), tr::to_string(t.first_refusal));
  }
  return {};
}

// The first few of `items` for a message, comma-separated.
std::string listed(const std::vector<std::string>& items) {
  constexpr std::size_t kShown = 4;
  std::string out;
  for (std::size_t i = 0; i < items.size() && i < kShown; ++i)
    out += (i > 0 ? ", " : "") + excerpt(items[i], 16);
  return items.size() > kShown ? out + ", ..." : out;
}

// One CSV holds one sensor module seen on one bus: rows of two modules (or of one module logged
// on two interfaces) would interleave as if they were one sensor, which `fuse` cannot tell.
Expected<void> check_one_source(const DecodeConfig& cfg, const DecodedLog& log) {
  std::set<std::uint32_t> ids;
  for (const auto& s : log.samples) ids.insert(s.sensor_id);
  if (ids.size() > 1) {
    std::vector<std::string> names;
    for (const auto id : ids) names.push_back(std::to_string(id));
    return Unexpected(cfg.input + ": samples of " + std::to_string(ids.size()) +
                      " sensor modules (sensor_id " + listed(names) +
                      "); one CSV holds one module: choose it with --sensor-id");
  }
  if (log.interfaces.size() > 1)
    return Unexpected(cfg.input + ": the mapped frames were logged on " +
                      std::to_string(log.interfaces.size()) + " interfaces (" +
                      listed({log.interfaces.begin(), log.interfaces.end()}) +
                      "); choose one with --interface");
  return {};
}

// Every record of --input (of --interface, when given) through the decoder; malformed lines are
// reported and skipped, an unreadable log is an error.
Expected<DecodedLog> decode_log(const DecodeConfig& cfg, tr::SampleDecoder& decoder) {
  tr::CandumpReader reader(cfg.input);
  if (!reader.ok()) return Unexpected(reader.open_error());
  DecodedLog log;
  tr::CandumpRecord rec;
  while (reader.next(rec)) {
    if (!log.first_stamp) log.first_stamp = rec.frame.stamp_ns;
    if (!cfg.interface.empty() && rec.interface != cfg.interface) {
      ++log.other_interface;
      continue;
    }
    if (rec.frame.fd) ++log.fd_records;
    const std::size_t before = log.samples.size();
    const tr::FrameVerdict verdict = decoder.decode(rec.frame, log.samples);
    if (log.samples.size() > before) log.interfaces.insert(rec.interface);
    for (std::size_t k = before; k < log.samples.size(); ++k) {
      const std::uint32_t flags = log.samples[k].flags;
      if ((flags & tr::kSampleOutOfRange) && log.first_out_of_range_line == 0)
        log.first_out_of_range_line = reader.lines_read();
      if ((flags & tr::kSampleSaturated) && log.first_saturated_line == 0)
        log.first_saturated_line = reader.lines_read();
    }
    // A frame the mapping decodes is one decoded or refused, never of unknown id or non-data
    // (decoder.maps() again would be a second lookup of every frame).
    if (verdict == tr::FrameVerdict::kDecoded || tr::refused(verdict)) {
      auto& t = log.mapped_ids[rec.frame.id | (rec.frame.extended ? 0x80000000u : 0u)];
      ++t.frames;
      if (verdict == tr::FrameVerdict::kDecoded)
        ++t.decoded;
      else if (t.first_refusal == tr::FrameVerdict::kDecoded)
        t.first_refusal = verdict;
      if (tr::refused(verdict)) reader.take_back(rec);  // its stamp is untrusted
    }
  }
  for (const auto& e : reader.errors())
    std::fprintf(stderr, "ecompass decode: skipped malformed line %s\n",
                 reader.format_error(e).c_str());
  if (reader.malformed() > reader.errors().size())
    std::fprintf(stderr, "ecompass decode: ... %zu malformed lines in all\n", reader.malformed());
  if (!reader.fatal_error().empty()) return Unexpected(reader.fatal_error());
  if (const auto& first = reader.first_time_not_increasing())
    std::fprintf(stderr,
                 "ecompass decode: warning: %s; %zu records dropped in all (time_not_increasing)\n",
                 reader.format_error(*first).c_str(), reader.time_not_increasing());
  // A mapped stream of the chosen interface whose time is broken: what is left is not its
  // recording (other ECUs' frames do not matter here).
  const auto broken = reader.time_order_error([&](const std::string& iface, const tr::CanFrame& f) {
    return (cfg.interface.empty() || iface == cfg.interface) && decoder.maps(f);
  });
  if (!broken.empty()) return Unexpected(broken);
  log.records = reader.records();
  log.malformed = reader.malformed();
  if (cfg.sensor_id >= 0) {
    auto& v = log.samples;
    v.erase(std::remove_if(v.begin(), v.end(),
                           [&](const tr::SensorSample& s) {
                             return s.sensor_id != static_cast<std::uint32_t>(cfg.sensor_id);
                           }),
            v.end());
  }
  std::stable_sort(
      log.samples.begin(), log.samples.end(),
      [](const tr::SensorSample& a, const tr::SensorSample& b) { return a.stamp_ns < b.stamp_ns; });
  return log;
}

// The output's rows: columns t_s, acc 1-3, gyr 4-6, mag 7-9, and t_s exactly in ns (README
// "Time rules").
struct Rows {
  std::vector<std::vector<double>> columns = std::vector<std::vector<double>>(10);
  std::vector<std::int64_t> t_ns;
};

// A row starts at its first sample; later samples within `window_ns` join it if their kind's
// slot is still empty. Times relative to t0.
Rows group_rows(const std::vector<tr::SensorSample>& samples, std::int64_t window_ns,
                std::int64_t t0) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  Rows rows;
  std::int64_t row_start = 0;
  std::array<bool, tr::kSensorKindCount> filled{};
  bool open = false;
  for (const auto& s : samples) {
    const auto k = static_cast<std::size_t>(s.kind);
    if (!open || s.stamp_ns - row_start > window_ns || filled[k]) {
      row_start = s.stamp_ns;
      filled = {};
      open = true;
      rows.t_ns.push_back(s.stamp_ns - t0);
      rows.columns[0].push_back(static_cast<double>(s.stamp_ns - t0) * 1e-9);
      for (std::size_t c = 1; c < 10; ++c) rows.columns[c].push_back(nan);
    }
    filled[k] = true;
    const std::size_t base = s.kind == tr::SensorKind::kAccel  ? 1
                             : s.kind == tr::SensorKind::kGyro ? 4
                                                               : 7;
    for (std::size_t a = 0; a < 3; ++a)
      rows.columns[base + a].back() = s.value[static_cast<Eigen::Index>(a)];
  }
  return rows;
}

// The header and columns of the sensors the log holds: a module without a gyroscope gives no
// gyr_* columns (`fuse` then runs the gyro-free KF), not three columns without a value.
std::pair<std::vector<std::string>, std::vector<std::vector<double>>> present_columns(
    const std::vector<tr::SensorSample>& samples, const Rows& rows) {
  static const std::vector<std::string> kNames = {"t_s",   "acc_x", "acc_y", "acc_z", "gyr_x",
                                                  "gyr_y", "gyr_z", "mag_x", "mag_y", "mag_z"};
  std::array<bool, 3> present{};  // accel, gyro, mag: as the column groups 1-3, 4-6, 7-9
  for (const auto& s : samples)
    present[s.kind == tr::SensorKind::kAccel ? 0 : s.kind == tr::SensorKind::kGyro ? 1 : 2] = true;
  std::pair<std::vector<std::string>, std::vector<std::vector<double>>> out;
  for (std::size_t c = 0; c < kNames.size(); ++c) {
    if (c > 0 && !present[(c - 1) / 3]) continue;
    out.first.push_back(kNames[c]);
    out.second.push_back(rows.columns[c]);
  }
  return out;
}

void print_summary(const DecodeConfig& cfg, const DecodedLog& log, const tr::DecoderCounters& c,
                   std::size_t rows) {
  std::fprintf(
      stderr,
      "ecompass decode: %zu log records (%zu malformed lines skipped%s), %llu frames decoded, "
      "%llu samples, %zu rows -> %s\n",
      log.records, log.malformed,
      log.other_interface
          ? (", " + std::to_string(log.other_interface) + " on other interfaces").c_str()
          : "",
      static_cast<unsigned long long>(c.frames_decoded), static_cast<unsigned long long>(c.samples),
      rows, cfg.output.c_str());
  std::fprintf(
      stderr,
      "ecompass decode: counters: unknown_id %llu, non_data %llu, dlc_too_short %llu, "
      "crc_errors %llu, "
      "counter_repeated %llu, counter_stale %llu, frames_lost %llu, out_of_range %llu, "
      "saturated %llu, non_finite %llu\n",
      static_cast<unsigned long long>(c.unknown_id), static_cast<unsigned long long>(c.non_data),
      static_cast<unsigned long long>(c.dlc_too_short),
      static_cast<unsigned long long>(c.crc_errors),
      static_cast<unsigned long long>(c.counter_repeated),
      static_cast<unsigned long long>(c.counter_stale),
      static_cast<unsigned long long>(c.frames_lost),
      static_cast<unsigned long long>(c.out_of_range), static_cast<unsigned long long>(c.saturated),
      static_cast<unsigned long long>(c.non_finite));
  // What the CSV cannot flag, named by its first line (0: none).
  const auto warn_first = [&](std::size_t line, const char* what, std::uint64_t n,
                              const char* counter) {
    if (line > 0)
      std::fprintf(stderr,
                   "ecompass decode: warning: %s:%zu: %s, written to the CSV as read (%llu "
                   "samples in all, %s)\n",
                   cfg.input.c_str(), line, what, static_cast<unsigned long long>(n), counter);
  };
  warn_first(log.first_out_of_range_line, "a value outside its DBC signal's range", c.out_of_range,
             "out_of_range");
  warn_first(log.first_saturated_line, "the sensor reported saturation", c.saturated, "saturated");
  if (!cfg.absolute_time && log.first_stamp)
    std::fprintf(stderr, "ecompass decode: t_s = seconds since %lld.%09lld (the first frame)\n",
                 static_cast<long long>(*log.first_stamp / 1'000'000'000),
                 static_cast<long long>(*log.first_stamp % 1'000'000'000));
}

// When nothing decoded: a log of one frame kind read with the reference module of the other
// (its CAN FD frame carries every sensor under other ids), said with the option that fixes it.
std::string frame_kind_hint(const DecodeConfig& cfg, const DecodedLog& log) {
  if (!cfg.dbc.empty() || !cfg.mapping.empty() || log.records == 0) return "";
  if (!cfg.fd && log.fd_records > 0)
    return "; the log holds CAN FD frames (" + std::to_string(log.fd_records) + " of " +
           std::to_string(log.records) + "): the reference module's FD variant is --fd";
  if (cfg.fd && log.fd_records == 0)
    return "; the log holds classic CAN frames only, and --fd reads the FD variant: drop --fd";
  return "";
}

int run_decode(const DecodeConfig& cfg) {
  auto decoder = make_decoder(cfg);
  if (!decoder) return fail(decoder.error());
  const auto log = decode_log(cfg, *decoder);
  if (!log) return fail(log.error());
  if (auto one = check_one_source(cfg, *log); !one) return fail(one.error());
  if (auto mapped = check_mapped_ids(*log); !mapped) return fail(mapped.error());
  const std::int64_t t0 = cfg.absolute_time ? 0 : log->first_stamp.value_or(0);
  const Rows rows = group_rows(log->samples, static_cast<std::int64_t>(cfg.window_ms * 1e6), t0);
  const tr::DecoderCounters c = decoder->counters();
  // Nothing decoded: an error, and an existing output stays as it was (no header-only file).
  if (c.samples == 0 || rows.columns[0].empty()) {
    const std::string filter = c.samples > 0 ? " for --sensor-id"
                               : log->other_interface > 0
                                   ? " on --interface " + cfg.interface + " (" +
                                         std::to_string(log->other_interface) +
                                         " records on other interfaces)"
                                   : "";
    return fail("no sensor sample decoded from " + cfg.input + filter + "; " + cfg.output +
                " not written" + frame_kind_hint(cfg, *log));
  }
  const auto [header, columns] = present_columns(log->samples, rows);
  if (auto e = write_file_atomically(cfg.output, format_csv(header, columns, 12, {{0, rows.t_ns}}));
      !e)
    return fail(e.error());
  print_summary(cfg, *log, c, rows.columns[0].size());
  return kExitOk;
}

}  // namespace

void add_decode_command(CLI::App& app, Command& command) {
  auto cfg = std::make_shared<DecodeConfig>();
  auto* sub = app.add_subcommand("decode", "Decode a candump log into the sensor CSV (body frame)");
  sub->add_option("--input", cfg->input, "candump log (candump -l format)")->required();
  sub->add_option("--output", cfg->output, "CSV: t_s,acc_*,gyr_*,mag_* (m/s^2, rad/s, uT)")
      ->required();
  auto* dbc =
      sub->add_option("--dbc", cfg->dbc,
                      "DBC file (default: the reference module's ecompass_module_classic.dbc, or "
                      "_fd.dbc with --fd)");
  auto* mapping =
      sub->add_option("--mapping", cfg->mapping,
                      "Mapping YAML (default: the reference module's ecompass_module_classic.yaml, "
                      "or _fd.yaml with --fd)");
  sub->add_flag("--fd", cfg->fd, "Use the CAN FD variant of the reference module (as reader --fd)")
      ->excludes(dbc)
      ->excludes(mapping);
  sub->add_option("--window-ms", cfg->window_ms, "Samples this close (ms) share a row (default 1)")
      ->check(component::finite_in(0, 1000, "ms"));
  sub->add_option("--interface", cfg->interface, "Only frames logged on this interface");
  sub->add_option("--sensor-id", cfg->sensor_id, "Only samples of this sensor_id")
      ->check(component::integer_in(0, 4294967295LL));
  sub->add_flag("--absolute-time", cfg->absolute_time, "t_s in seconds since the epoch");
  sub->add_flag("--strict-dbc", cfg->strict_dbc,
                "Refuse a DBC with any malformed statement (default: skip those the mapping does "
                "not use, with a warning)");
  sub->callback([cfg, &command] { command.run = [cfg] { return run_decode(*cfg); }; });
}

}  // namespace ecompass::cli
