// `ecompass calibrator`: one process calibrates every sensor module on the domain (or only
// --sensor-id): raw magnetometer and accelerometer samples (ecompass/raw/accel, or the
// accelerometer part of ecompass/raw/imu: `reader --imu-topic`) go to a CalibratorCore per
// sensor_id (calibration/calibrator_core.hpp: pairing, input checks, online fit, acceptance,
// commands, state), made on the sensor's first sample; the accepted calibration is published
// durable (late joiners get it at once), the corrected samples as they come, and each sensor's
// state is persisted so a restart resumes. This file is wiring: options -> participant -> typed
// readers and writers -> cores, and the state files.
//
// State files (--state PATH): the file of sensor S is PATH with "{sensor}" replaced by S. A PATH
// without "{sensor}" names the file itself when the process serves one sensor (--sensor-id or
// --calibration), and otherwise gets "-S" before its extension (state.json -> state-imu0.json).
// Default: $XDG_STATE_HOME/ecompass/calibrator-{sensor}.json (else ~/.local/state/..., else
// /var/lib/...). "{sensor}" in a folder, an existing device or a folder is refused as PATH. At
// start every sensor with a saved state is resumed and its calibration
// published at once. A sensor_id that cannot name a file (other than letters, digits, '.', '_',
// '-', or starting with '.') is refused and counted (bad_sensor_id).
//
// Commands: ecompass/calibration/command (START_NEW, RESET, RELOAD; an empty sensor_id
// addresses every sensor), or from the command line:
//   ecompass calibrator --reset            start with no calibration and an empty buffer
//   ecompass calibrator --send reset|start-new|reload [--sensor-id S]   tell running calibrators
//                                          (every sensor, or S), then exit
// A fixed calibration (`--calibration CALIB.json` from `ecompass calibrate`) is one module's:
// it serves only --sensor-id (default imu0) and disables refits.
//
// Status counters (summed over the sensors served): mag_in, accel_in, calibrated_out, kept,
// dropped, refits, accepted, rejected, commands, state_saves, state_save_errors, command_errors
// (a RELOAD of an unusable state file, or a RESET whose file could not be kept aside as
// FILE.before-reset, refused: nothing changed, logged as an error), sensors, and
// refusals: non_finite, value_out_of_range, time_out_of_range, time_not_increasing,
// time_in_future, other_sensor, bad_sensor_id, sensors_refused, bad_command, imu_duplicates
// (accelerometer samples that came on both raw/accel and raw/imu and were taken once).
#include <spdlog/spdlog.h>

#include <cstdlib>
#include <filesystem>
#include <thread>

#include "background_worker.hpp"
#include "commands.hpp"
#include "ecompass.h"
#include "ecompass/calibration/calibration_json.hpp"
#include "ecompass/calibration/calibration_state_file.hpp"
#include "ecompass/calibration/calibrator_core.hpp"
#include "ecompass/component/common_options.hpp"
#include "ecompass/component/imu_source.hpp"
#include "ecompass/component/option_checks.hpp"
#include "ecompass/component/shutdown.hpp"
#include "ecompass/component/status_reporter.hpp"
#include "ecompass/component/yaml_config.hpp"
#include "ecompass/dds/bounded.hpp"
#include "ecompass/dds/participant.hpp"
#include "ecompass/dds/refusal_counters.hpp"
#include "ecompass/dds/sensor_table.hpp"
#include "ecompass/dds/subscription.hpp"
#include "ecompass/dds/time.hpp"
#include "ecompassPubSubTypes.h"

namespace ecompass::cli {

namespace {

using calibration::CalibratorCommand;
using calibration::CalibratorCore;
using calibration::PublishedCalibration;
using ImuVia = component::ImuSourceSelector::Via;
using eprosima::fastdds::dds::DataWriter;

struct CalibratorConfig {
  component::CommonOptions common;
  bool restricted = false;  // --sensor-id given: serve that sensor only
  std::string state;        // state file template (see above)
  std::string fixed;        // --calibration: a fixed calibration JSON, no refits
  bool reset = false;
  std::string send;             // --send: publish a command and exit
  double send_wait_s = 10.0;    // --send-wait: how long --send waits for a calibrator to match
  double save_period_s = 10.0;  // also save the buffer this often while it changes
  std::size_t max_sensors = 64;
};

// ---- state files ----

std::string default_state_dir() {
  if (const char* x = std::getenv("XDG_STATE_HOME"); x && *x) return std::string(x) + "/ecompass";
  if (const char* h = std::getenv("HOME"); h && *h)
    return std::string(h) + "/.local/state/ecompass";
  return "/var/lib/ecompass";
}

constexpr const char* kSensorField = "{sensor}";

std::string state_template(const CalibratorConfig& cfg, bool one_sensor) {
  if (cfg.state.empty()) return default_state_dir() + "/calibrator-" + kSensorField + ".json";
  if (cfg.state.find(kSensorField) != std::string::npos || one_sensor) return cfg.state;
  const std::filesystem::path p(cfg.state);
  return (p.parent_path() / (p.stem().string() + "-" + kSensorField + p.extension().string()))
      .string();
}

std::string state_path(std::string path, const std::string& sensor) {
  for (auto at = path.find(kSensorField); at != std::string::npos;
       at = path.find(kSensorField, at + sensor.size())) {
    path.replace(at, std::string(kSensorField).size(), sensor);
  }
  return path;
}

// The sensors with a saved state under `tmpl` (one "{sensor}" in the file name).
std::vector<std::string> saved_sensors(const std::string& tmpl) {
  const std::filesystem::path p(tmpl);
  const std::string name = p.filename().string();
  const auto at = name.find(kSensorField);
  std::vector<std::string> ids;
  if (at == std::string::npos || p.parent_path().string().find(kSensorField) != std::string::npos)
    return ids;
  const std::string prefix = name.substr(0, at),
                    suffix = name.substr(at + std::string(kSensorField).size());
  std::error_code ec;
  for (const auto& e :
       std::filesystem::directory_iterator(p.parent_path().empty() ? "." : p.parent_path(), ec)) {
    const std::string f = e.path().filename().string();
    if (f.size() <= prefix.size() + suffix.size() || f.rfind(prefix, 0) != 0 ||
        f.compare(f.size() - suffix.size(), suffix.size(), suffix) != 0) {
      continue;
    }
    const std::string id = f.substr(prefix.size(), f.size() - prefix.size() - suffix.size());
    if (dds::file_safe_sensor_id(id)) ids.push_back(id);
  }
  return ids;
}

// A --state that cannot work as a file per sensor, refused before anything is made: "{sensor}"
// in a folder (the folder would be made per sensor, but a restart finds saved states by listing
// one folder, so it would resume nothing), or an existing device or folder (/dev/null would
// give /dev/null-imu0: a stray file in /dev, not "no state").
std::string state_option_error(const std::string& state) {
  if (state.empty()) return "is empty: give a file (for example state/{sensor}.json)";
  const std::filesystem::path p(state);
  if (p.parent_path().string().find(kSensorField) != std::string::npos)
    return "{sensor} may appear only in the file name, not in a folder: " + state;
  if (p.filename().empty()) return "names a folder, not a file: " + state;
  std::error_code ec;
  const auto st = std::filesystem::status(p, ec);
  if (std::filesystem::exists(st) && !std::filesystem::is_regular_file(st))
    return "exists and is not a regular file (a device or folder): " + state +
           "; a state file per sensor is written there";
  return "";
}

Expected<void> make_parent_dir(const std::string& path) {
  const auto dir = std::filesystem::path(path).parent_path();
  std::error_code ec;
  if (!dir.empty()) std::filesystem::create_directories(dir, ec);
  if (ec) return Unexpected("cannot create directory " + dir.string() + ": " + ec.message());
  return {};
}

calibration::CalibratorStore file_store(const std::string& path) {
  return {[path](const calibration::OnlineCalibrator::Params& params) {
            return calibration::read_calibrator_state(path, params);
          },
          [path](const calibration::OnlineCalibrator& c) -> Expected<void> {
            if (auto made = make_parent_dir(path); !made)
              return Unexpected(path + ": " + made.error());
            return calibration::save_calibrator_state(path, c);
          },
          path, [path] { return calibration::keep_state_before_reset(path); }};
}

// ---- the wire ----

CalibrationModel to_idl_model(calibration::Model m) {
  switch (m) {
    case calibration::Model::kSphere:
      return CALIBRATION_SPHERE;
    case calibration::Model::kDiag:
      return CALIBRATION_DIAGONAL;
    case calibration::Model::kFull:
      return CALIBRATION_FULL;
    default:
      return CALIBRATION_NONE;
  }
}

MagCalibration to_idl(const PublishedCalibration& v, const std::string& sensor) {
  MagCalibration c;
  dds::assign_prechecked(c.sensor_id(), sensor, "sensor_id");
  c.stamp(dds::to_stamp(v.stamp_ns));
  c.seq(v.seq);
  c.model(to_idl_model(v.model));
  c.quality(v.poor ? QUALITY_POOR : QUALITY_GOOD);
  c.hard_iron_uT(dds::to_idl(v.hard_iron_uT));
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) c.soft_iron().m()[r][k] = v.soft_iron(r, k);
  c.field_uT(v.field_uT);
  c.dip_deg(v.dip_deg);
  c.fit_error_pct(v.fit_error_pct);
  c.coverage_pct(v.coverage_pct);
  c.heading_uncertainty_deg(v.heading_uncertainty_deg);
  c.condition_number(v.condition_number);
  c.samples(static_cast<std::uint32_t>(v.samples));
  c.hint(v.hint.substr(0, TEXT_MAX_LENGTH));
  return c;
}

// A fixed calibration file is sequence 1, stamped when loaded; it has no condition number.
PublishedCalibration from_file(const calibration::MagCalibrationFile& f) {
  PublishedCalibration v;
  v.stamp_ns = dds::wall_clock_ns();
  v.seq = 1;
  calibration::parse_model(f.model, v.model);
  v.poor = f.quality == "poor";
  v.hard_iron_uT = f.hard_iron_uT;
  v.soft_iron = f.soft_iron;
  calibration::copy_metrics(f, v);
  v.hint = f.hint;
  return v;
}

// ---- per sensor ----

struct Writers {
  DataWriter* calibration;
  DataWriter* calibrated;
};

// How each sensor's core starts: resumed from its file, reset, or with the fixed calibration.
struct CoreStart {
  calibration::CalibratorCoreParams params;
  std::string state_template;
  bool reset = false;
  std::optional<PublishedCalibration> fixed;
  CalibratorCore::Executor background;  // refits and state saves, off the receive path
};

struct SensorCalibrator {
  SensorCalibrator(const std::string& sensor, const CoreStart& start, Writers w)
      : core(make_core(sensor, start, w)) {
    core.run_background_with(start.background);
    // RESET drops the calibration: the sensor's instance is unregistered (and, by the writer's
    // default autodispose, disposed), so the durable topic no longer offers it to late joiners;
    // subscribers see a sample without valid data, which they skip. The next accepted fit
    // registers it again.
    core.withdraw_with([sensor, w] {
      MagCalibration key;
      dds::assign_prechecked(key.sensor_id(), sensor, "sensor_id");
      const auto rc = w.calibration->unregister_instance(&key, eprosima::fastdds::dds::HANDLE_NIL);
      if (rc != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK)
        spdlog::error(
            "{}: the dropped calibration could not be withdrawn from {} (return code {}); "
            "late joiners may still get it",
            sensor, dds::topics::kCalibrationMag, rc());
    });
    core.publish_current();
  }
  static CalibratorCore make_core(const std::string& sensor, const CoreStart& start, Writers w) {
    auto publish = [sensor, w](const PublishedCalibration& v) {
      MagCalibration c = to_idl(v, sensor);
      w.calibration->write(&c);
      spdlog::info(
          "{}: calibration #{}: hard iron ({:.2f}, {:.2f}, {:.2f}) uT, field {:.2f} uT, fit error "
          "{:.2f}%, coverage {:.0f}%, heading sigma {:.2f} deg",
          sensor, v.seq, v.hard_iron_uT.x(), v.hard_iron_uT.y(), v.hard_iron_uT.z(), v.field_uT,
          v.fit_error_pct, v.coverage_pct, v.heading_uncertainty_deg);
    };
    auto notice = [sensor](CalibratorCore::Level level, const std::string& text) {
      if (level == CalibratorCore::Level::kError)
        spdlog::error("{}: {}", sensor, text);
      else if (level == CalibratorCore::Level::kWarning)
        spdlog::warn("{}: {}", sensor, text);
      else
        spdlog::info("{}: {}", sensor, text);
    };
    if (start.fixed) return CalibratorCore(start.params, *start.fixed, publish, notice);
    return CalibratorCore(
        start.params, file_store(state_path(start.state_template, sensor)), publish, notice,
        start.reset ? CalibratorCore::Start::kReset : CalibratorCore::Start::kResume);
  }
  CalibratorCore core;
  component::ImuSourceSelector imu_source;  // accel from raw/accel or raw/imu (reader --imu-topic)
};

struct CalibratorState {
  dds::SensorTable<SensorCalibrator> sensors;
  std::uint64_t bad_command = 0;
  std::uint64_t written = 0;  // calibrated samples of every sensor (the --samples bound)

  std::uint64_t out() const { return written; }
  component::Counters counters() {
    calibration::CalibratorCounters c;
    std::uint64_t imu_duplicates = 0;
    sensors.for_each([&](const std::string&, SensorCalibrator& s) {
      c += s.core.counters();
      imu_duplicates += s.imu_source.duplicates();
    });
    component::Counters out{{"mag_in", c.mag_in},
                            {"accel_in", c.accel_in},
                            {"calibrated_out", c.calibrated_out},
                            {"kept", c.kept},
                            {"dropped", c.dropped},
                            {"saturated", c.saturated},
                            {"refits", c.refits},
                            {"accepted", c.accepted},
                            {"rejected", c.rejected},
                            {"commands", c.commands},
                            {"state_saves", c.state_saves},
                            {"state_save_errors", c.state_save_errors},
                            {"command_errors", c.command_errors},
                            {"sensors", sensors.size()},
                            {"bad_command", bad_command},
                            {"imu_duplicates", imu_duplicates}};
    dds::add_refusal_counters(c.refused, sensors.counters(), out);
    return out;
  }
  // Health, detail and progress (the least covered sensor's) for the status topic.
  void report(component::StatusReporter& status, bool final = false) {
    Health health = sensors.size() == 0 ? HEALTH_WARNING : HEALTH_OK;
    double progress = sensors.size() == 0 ? 0.0 : 100.0;
    std::size_t calibrated = 0;
    std::string detail = "waiting for samples", unsaved;
    sensors.for_each([&](const std::string& id, SensorCalibrator& s) {
      const auto& a = s.core.active();
      if (!a || a->poor) health = HEALTH_WARNING;
      calibrated += a ? 1 : 0;
      if (!s.core.fixed()) progress = std::min(progress, s.core.progress().coverage_pct);
      detail = s.core.detail();
      if (unsaved.empty() && !s.core.save_error().empty())
        unsaved = "; state of '" + id + "' not saved: " + s.core.save_error();
    });
    if (sensors.size() > 1)
      detail = fmt::format("{} sensors, {} calibrated", sensors.size(), calibrated);
    // A calibration that cannot be saved is lost at the next restart: not a healthy state.
    if (!unsaved.empty()) health = HEALTH_WARNING;
    detail += unsaved;
    status.report(final ? HEALTH_STOPPED : health, final ? "stopped; " + detail : detail, progress,
                  counters(), final);
  }
};

std::optional<CalibratorCommand> from_idl(CalibrationCommandKind k) {
  switch (k) {
    case CALIBRATION_COMMAND_START_NEW:
      return CalibratorCommand::kStartNew;
    case CALIBRATION_COMMAND_RESET:
      return CalibratorCommand::kReset;
    case CALIBRATION_COMMAND_RELOAD:
      return CalibratorCommand::kReload;
  }
  return std::nullopt;
}

void subscribe(dds::Subscriptions& subs, dds::Participant& p, CalibratorState& state,
               DataWriter& out, const component::RunBound& bound, const std::string& only) {
  // The accelerometer, from ecompass/raw/accel or the accelerometer part of ecompass/raw/imu.
  const auto accel = [&state](const auto& sample, ImuVia via, const Vector3& value) {
    auto* s = state.sensors.get(sample.sensor_id().to_string());
    if (s == nullptr) return;
    const std::int64_t stamp_ns = dds::to_ns_checked(sample.stamp());
    constexpr auto kPart = component::ImuSourceSelector::Part::kAccel;
    if (!s->imu_source.wanted(via, kPart, stamp_ns)) return;  // a copy of one taken
    if (s->core.on_accel(stamp_ns, dds::to_eigen(value), dds::wall_clock_ns()) ==
        fusion::InputVerdict::kAccepted)
      s->imu_source.accepted(via, kPart, stamp_ns);
  };
  subs.add(
      p, dds::specs::kRawAccel,
      [accel](const AccelSample& a) { accel(a, ImuVia::kSeparate, a.specific_force_mps2()); },
      only);
  auto imu = subs.add_optional(
      p, dds::specs::kRawImu,
      [accel](const ImuSample& m) {
        if ((m.accel_flags() & SAMPLE_FLAG_ABSENT) == 0)
          accel(m, ImuVia::kCombined, m.specific_force_mps2());
      },
      only);
  if (!imu)
    spdlog::warn("{}: not read, the accelerometer only from {} ({})", dds::topics::kRawImu,
                 dds::topics::kRawAccel, imu.error());
  subs.add(p, dds::specs::kCalibrationCommand, [&](const CalibrationCommand& cmd) {
    const auto command = from_idl(cmd.command());
    if (!command) return void(++state.bad_command);
    if (cmd.sensor_id().size() == 0) {
      state.sensors.for_each(
          [&](const std::string&, SensorCalibrator& s) { s.core.on_command(*command); });
    } else if (auto* s = state.sensors.get(cmd.sensor_id().to_string())) {
      s->core.on_command(*command);
    }
  });
  subs.add(
      p, dds::specs::kRawMag,
      [&](const MagSample& m) {
        if (bound.done(state.out()))
          return false;  // --samples / --duration reached: leave the rest unread
        auto* s = state.sensors.get(m.sensor_id().to_string());
        if (s == nullptr) return true;
        const auto r =
            s->core.on_mag(dds::to_ns_checked(m.stamp()), dds::to_eigen(m.field_uT()),
                           dds::wall_clock_ns(), (m.flags() & SAMPLE_FLAG_SATURATED) != 0);
        if (r.verdict != fusion::InputVerdict::kAccepted) return true;
        CalibratedMagSample c;
        c.sensor_id(m.sensor_id());
        c.stamp(m.stamp());
        c.seq(m.seq());
        c.flags(m.flags() | (r.calibration_seq != 0 ? 0u : SAMPLE_FLAG_UNCALIBRATED));
        c.field_uT(dds::to_idl(r.field_uT));
        c.calibration_sequence(r.calibration_seq);
        out.write(&c);
        ++state.written;
        return true;
      },
      only);
}

int send_command(CalibratorConfig& cfg) {
  CalibrationCommandKind kind;
  if (cfg.send == "start-new")
    kind = CALIBRATION_COMMAND_START_NEW;
  else if (cfg.send == "reset")
    kind = CALIBRATION_COMMAND_RESET;
  else if (cfg.send == "reload")
    kind = CALIBRATION_COMMAND_RELOAD;
  else {
    spdlog::error("--send: expected start-new, reset or reload, got '{}'", cfg.send);
    return kExitUsage;
  }
  dds::Participant p(component::participant_config(cfg.common));
  const auto& spec = dds::specs::kCalibrationCommand;
  auto& w = p.create_writer(p.topic<CalibrationCommandPubSubType>(spec.name),
                            p.writer_qos(spec.writer_profile));
  // Wait for calibrators to match, so the command is not sent into the void. Discovery takes
  // ~0.2 s with multicast and ~1 s through a Discovery Server, longer on a loaded host (3 s was
  // too short under the sanitizers): --send-wait bounds it.
  eprosima::fastdds::dds::PublicationMatchedStatus st;
  const auto give_up = std::chrono::steady_clock::now() +
                       std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                           std::chrono::duration<double>(cfg.send_wait_s));
  while (!component::shutdown_requested()) {
    w.get_publication_matched_status(st);
    if (st.current_count > 0 || std::chrono::steady_clock::now() >= give_up) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (st.current_count == 0) {
    spdlog::error("no calibrator listening on domain {} (waited up to {} s, --send-wait)",
                  p.config().domain_id, cfg.send_wait_s);
    return kExitFailure;
  }
  CalibrationCommand c;
  dds::assign_prechecked(c.sensor_id(), cfg.restricted ? cfg.common.sensor_id : "", "sensor_id");
  c.stamp(dds::to_stamp(dds::wall_clock_ns()));
  c.command(kind);
  w.write(&c);
  w.wait_for_acknowledgments(eprosima::fastrtps::Duration_t(3, 0));
  // What was matched is every calibrator on the domain, not those serving the sensor named.
  spdlog::info("sent '{}' to {} calibrator(s){}", cfg.send, st.current_count,
               cfg.restricted ? " for sensor '" + cfg.common.sensor_id +
                                    "' (a calibrator that does not serve it ignores it)"
                              : " for every sensor each serves");
  p.set_exit_status(kExitOk);
  return kExitOk;
}

std::optional<CoreStart> core_start(const CalibratorConfig& cfg) {
  CoreStart start;
  start.params.save_period_s = cfg.save_period_s;
  start.reset = cfg.reset;
  start.state_template = state_template(cfg, cfg.restricted || !cfg.fixed.empty());
  // A state saved by a calibrator of one sensor (--sensor-id) is not what a calibrator of every
  // sensor reads: it used to start clean beside it without a word.
  std::error_code ec;
  if (start.state_template != cfg.state && !cfg.state.empty() &&
      std::filesystem::is_regular_file(cfg.state, ec))
    spdlog::warn(
        "{} is not read: serving every sensor, the state files are {} (give --sensor-id to use "
        "{} as that sensor's state)",
        cfg.state, start.state_template, cfg.state);
  if (cfg.fixed.empty()) return start;
  const auto f = calibration::load_calibration_json(cfg.fixed);
  if (!f) {
    spdlog::error("{}", f.error());
    return std::nullopt;
  }
  start.fixed = from_file(*f);
  spdlog::info("fixed calibration from {} for sensor '{}' (refits off)", cfg.fixed,
               cfg.common.sensor_id);
  return start;
}

// The sensors whose calibration is published at once: the one served, or every saved one.
void make_known_sensors(CalibratorState& state, const CoreStart& start, const std::string& only) {
  if (!only.empty()) {
    state.sensors.get(only);
  } else if (!start.reset) {
    for (const auto& id : saved_sensors(start.state_template)) state.sensors.get(id);
  }
}

int run_calibrator(CalibratorConfig& cfg) {
  // --send is an operator's command, not the calibrator: it runs as the tools identity, whose
  // permissions allow publishing commands (the calibrator's only allow reading them).
  component::finalize(cfg.common, "calibrator", cfg.send.empty() ? "" : "tools");
  if (!cfg.send.empty()) return send_command(cfg);
  auto start = core_start(cfg);
  if (!start) return kExitFailure;
  // One worker for every sensor's refits and saves: a full-buffer fit takes tens of ms (seconds
  // under a sanitizer), during which the corrected stream would otherwise stand still. Declared
  // before the sensor table so that it outlives the cores' flush at stop.
  cli::BackgroundWorker worker;
  start->background = [&worker](std::function<void()> task) { worker.submit(std::move(task)); };
  if (auto made = start->fixed ? Expected<void>{} : make_parent_dir(start->state_template); !made) {
    spdlog::error("--state {}: {}", start->state_template, made.error());
    return kExitFailure;
  }
  const std::string only = cfg.restricted || start->fixed ? cfg.common.sensor_id : "";

  dds::Subscriptions subs;  // outlives the readers (declared before the participant)
  dds::Participant p(component::participant_config(cfg.common));
  const auto& cal_spec = dds::specs::kCalibrationMag;
  const auto& out_spec = dds::specs::kCalibratedMag;
  auto& cal_writer = p.create_writer(p.topic<MagCalibrationPubSubType>(cal_spec.name),
                                     p.writer_qos(cal_spec.writer_profile));
  auto& out_writer = p.create_writer(p.topic<CalibratedMagSamplePubSubType>(out_spec.name),
                                     p.writer_qos(out_spec.writer_profile));
  component::StatusReporter status(p, cfg.common.component_id, COMPONENT_CALIBRATOR, only);
  CalibratorState state{dds::SensorTable<SensorCalibrator>(
      only, cfg.max_sensors,
      [&](const std::string& id) {
        spdlog::info("calibrating sensor '{}' (state {})", id,
                     start->fixed ? "not saved" : state_path(start->state_template, id));
        return std::make_unique<SensorCalibrator>(id, *start, Writers{&cal_writer, &out_writer});
      },
      dds::file_safe_sensor_id)};
  make_known_sensors(state, *start, only);

  component::RunBound bound(cfg.common);
  auto binding = subs.bind();
  subscribe(subs, p, state, out_writer, bound, only);
  for (;;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    std::lock_guard<std::mutex> lock(subs.mutex());  // no reader call under it (data_callback.hpp)
    if (bound.done(state.out())) break;
    state.sensors.for_each([](const std::string&, SensorCalibrator& s) {
      s.core.poll();  // a refit finished while no sample came
      s.core.save_if_due();
    });
    if (status.due()) state.report(status);
  }
  binding.unbind();  // the receive thread must be free while the writers wait for acknowledgments
  std::vector<std::string> unsaved;  // SIGINT/SIGTERM: the last state of each sensor to disk
  state.sensors.for_each([&](const std::string& id, SensorCalibrator& s) {
    if (!s.core.flush()) unsaved.push_back(id);
  });
  out_writer.wait_for_acknowledgments(eprosima::fastrtps::Duration_t(5, 0));
  cal_writer.wait_for_acknowledgments(eprosima::fastrtps::Duration_t(2, 0));
  state.report(status, true);
  spdlog::info("stopped: {} sensors, {} samples out", state.sensors.size(), state.out());
  // A stop that loses what was learned is not a clean one (systemd restarts on failure).
  const int code = unsaved.empty() ? kExitOk : kExitFailure;
  if (!unsaved.empty())
    spdlog::error(
        "the state of {} sensor(s) was not saved at stop (first: '{}'); what was "
        "learned since its last good save is lost",
        unsaved.size(), unsaved.front());
  p.set_exit_status(code);
  return code;
}

}  // namespace

void add_calibrator_command(CLI::App& app, Command& command) {
  auto cfg = std::make_shared<CalibratorConfig>();
  auto* sub = app.add_subcommand("calibrator", "Online hard/soft-iron calibration over DDS");
  component::add_common_options(*sub, cfg->common);
  auto* sensor = sub->get_option("--sensor-id");
  sensor->description("Calibrate only this sensor module (default: every module on the domain)");
  sensor->default_str("");  // not given means every module: --print-config shows none
  component::path_option(
      sub->add_option("--state", cfg->state,
                      "State file; {sensor} is replaced by the sensor id "
                      "(default $XDG_STATE_HOME/ecompass/calibrator-{sensor}.json)"))
      ->check(state_option_error);
  // A fixed calibration is one module's: --sensor-id's, imu0 when not given (said at start).
  auto* fixed = component::path_option(
      sub->add_option("--calibration", cfg->fixed,
                      "Use this fixed calibration JSON (from `ecompass calibrate`) for "
                      "--sensor-id (imu0 when not given); no refits"));
  auto* reset = sub->add_flag("--reset", cfg->reset,
                              "Start with no calibration (ignore and replace the saved state)");
  reset->excludes(fixed);
  sub->add_option("--send", cfg->send,
                  "Send a command to running calibrators (every sensor, or --sensor-id) and exit: "
                  "start-new|reset|reload")
      ->check(CLI::IsMember({"start-new", "reset", "reload"}))
      ->excludes(reset)
      ->excludes(fixed);
  sub->add_option("--send-wait", cfg->send_wait_s,
                  "How long --send waits for a running calibrator to be discovered, s")
      ->check(component::finite_in(0.1, 3600, "s"))
      ->capture_default_str();
  sub->add_option("--save-period", cfg->save_period_s,
                  "Save the state at least this often while it changes, s")
      ->check(component::finite_in(0.01, 86400, "s"))
      ->capture_default_str();
  sub->add_option("--max-sensors", cfg->max_sensors,
                  "Serve at most this many sensor modules (others are counted)")
      ->check(component::integer_in(1, 4096))
      ->capture_default_str();
  sub->callback([cfg, sensor, &command] {
    // Whether --sensor-id was given is known once a --config file was applied (after parsing).
    command.run = [cfg, sensor] {
      cfg->restricted = sensor->count() > 0;
      return run_calibrator(*cfg);
    };
  });
}

}  // namespace ecompass::cli
