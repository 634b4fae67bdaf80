// `ecompass calibrator`: subscribes to raw magnetometer (and accelerometer) samples of one
// sensor, runs the online calibrator, publishes the accepted calibration (durable: late joiners
// get it at once) and the corrected samples, and persists its state so a restart resumes.
//
// Commands: ecompass/calibration/command (START_NEW, RESET, RELOAD), or from the command line:
//   ecompass calibrator --reset            start with no calibration and an empty buffer
//   ecompass calibrator --send reset|start-new|reload   tell running calibrators, then exit
// A fixed calibration (`--calibration CALIB.json` from `ecompass calibrate`) disables refits.
//
// Status counters: mag_in, accel_in, calibrated_out, kept, dropped, refits, accepted, rejected,
// commands, state_saves, state_save_errors.
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <spdlog/spdlog.h>

#include <cstdlib>
#include <deque>
#include <filesystem>
#include <thread>

#include "atomic_file.hpp"
#include "ecompass/calibration/calibration_json.hpp"
#include "ecompass/calibration/calibration_state_file.hpp"
#include "commands.hpp"
#include "ecompass.h"
#include "ecompassPubSubTypes.h"
#include "ecompass/calibration/online_calibrator.hpp"
#include "ecompass/component/common_options.hpp"
#include "ecompass/component/option_checks.hpp"
#include "ecompass/component/shutdown.hpp"
#include "ecompass/component/status_reporter.hpp"
#include "ecompass/dds/bounded.hpp"
#include "ecompass/dds/data_callback.hpp"
#include "ecompass/dds/participant.hpp"
#include "ecompass/dds/time.hpp"
#include "ecompass/dds/topics.hpp"

namespace ecompass::cli {

namespace {

using calibration::OnlineCalibrator;

struct CalibratorConfig {
  component::CommonOptions common;
  std::string state;            // state file; default under $XDG_STATE_HOME or ~/.local/state
  std::string fixed;            // --calibration: a fixed calibration JSON, no refits
  bool reset = false;
  std::string send;             // --send: publish a command and exit
  double save_period_s = 10.0;  // also save the buffer this often while it changes
  double accel_pairing_s = 0.05;
};

std::string default_state_path(const std::string& sensor) {
  std::string base;
  if (const char* x = std::getenv("XDG_STATE_HOME"); x && *x) {
    base = x;
  } else if (const char* h = std::getenv("HOME"); h && *h) {
    base = std::string(h) + "/.local/state";
  } else {
    base = "/var/lib";
  }
  return base + "/ecompass/calibrator-" + sensor + ".json";
}

CalibrationModel to_idl_model(calibration::Model m) {
  switch (m) {
    case calibration::Model::kSphere: return CALIBRATION_SPHERE;
    case calibration::Model::kDiag: return CALIBRATION_DIAGONAL;
    case calibration::Model::kFull: return CALIBRATION_FULL;
    default: return CALIBRATION_NONE;
  }
}

CalibrationModel model_from_name(const std::string& m) {
  if (m == "sphere") return CALIBRATION_SPHERE;
  if (m == "diag") return CALIBRATION_DIAGONAL;
  if (m == "full") return CALIBRATION_FULL;
  return CALIBRATION_NONE;
}

// The calibration in force, whatever its origin (online fit or fixed file), as published.
struct ActiveCalibration {
  bool valid = false;
  MagCalibration sample;  // what goes on the wire
  Eigen::Vector3d hard_iron = Eigen::Vector3d::Zero();
  Eigen::Matrix3d soft_iron = Eigen::Matrix3d::Identity();
  Eigen::Vector3d apply(const Eigen::Vector3d& raw) const { return soft_iron * (raw - hard_iron); }
};

void set_matrix(MagCalibration& c, const Eigen::Matrix3d& m) {
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) c.soft_iron().m()[r][k] = m(r, k);
}

// What both origins of a calibration (an online fit, a calibration file) provide.
struct CalibrationValues {
  std::int64_t stamp_ns = 0;
  std::uint64_t seq = 0;
  CalibrationModel model = CALIBRATION_NONE;
  bool poor = false;
  Eigen::Vector3d hard_iron = Eigen::Vector3d::Zero();
  Eigen::Matrix3d soft_iron = Eigen::Matrix3d::Identity();
  double field_uT = 0, dip_deg = 0, fit_error_pct = 0, coverage_pct = 0, heading_uncertainty_deg = 0;
  double condition_number = std::numeric_limits<double>::quiet_NaN();
  std::size_t samples = 0;
  std::string hint;
};

// The fit metrics both origins name alike (calibration::FitMetrics, MagCalibrationFile).
template <typename Metrics>
void copy_metrics(const Metrics& m, CalibrationValues& v) {
  v.field_uT = m.field_uT;
  v.dip_deg = m.dip_deg;
  v.fit_error_pct = m.fit_error_pct;
  v.coverage_pct = m.coverage_pct;
  v.heading_uncertainty_deg = m.heading_uncertainty_deg;
  v.samples = static_cast<std::size_t>(m.samples);
}

ActiveCalibration make_active(const CalibrationValues& v, const std::string& sensor) {
  ActiveCalibration a;
  a.valid = true;
  a.hard_iron = v.hard_iron;
  a.soft_iron = v.soft_iron;
  auto& c = a.sample;
  dds::assign_bounded(c.sensor_id(), sensor, "sensor_id");
  c.stamp(dds::to_stamp(v.stamp_ns));
  c.seq(v.seq);
  c.model(v.model);
  c.quality(v.poor ? QUALITY_POOR : QUALITY_GOOD);
  c.hard_iron_uT(dds::to_idl(a.hard_iron));
  set_matrix(c, a.soft_iron);
  c.field_uT(v.field_uT);
  c.dip_deg(v.dip_deg);
  c.fit_error_pct(v.fit_error_pct);
  c.coverage_pct(v.coverage_pct);
  c.heading_uncertainty_deg(v.heading_uncertainty_deg);
  c.condition_number(v.condition_number);
  c.samples(static_cast<std::uint32_t>(v.samples));
  c.hint(v.hint.substr(0, TEXT_MAX_LENGTH));
  return a;
}

ActiveCalibration from_online(const OnlineCalibrator::Current& cur, const std::string& sensor,
                              std::uint64_t seq) {
  const auto& m = cur.fit.metrics;
  CalibrationValues v;
  v.stamp_ns = cur.accepted_ns;
  v.seq = seq;
  v.model = to_idl_model(cur.fit.model);
  v.poor = cur.fit.quality != calibration::Quality::kGood;
  v.hard_iron = cur.fit.calibration.hard_iron_uT;
  v.soft_iron = cur.fit.calibration.soft_iron;
  copy_metrics(m, v);
  v.condition_number = m.condition_number;
  v.hint = cur.fit.hint;
  return make_active(v, sensor);
}

// A fixed calibration file is sequence 1, stamped when loaded; it has no condition number.
ActiveCalibration from_file(const MagCalibrationFile& f, const std::string& sensor) {
  CalibrationValues v;
  v.stamp_ns = dds::wall_clock_ns();
  v.seq = 1;
  v.model = model_from_name(f.model);
  v.poor = f.quality == "poor";
  v.hard_iron = f.hard_iron_uT;
  v.soft_iron = f.soft_iron;
  copy_metrics(f, v);
  v.hint = f.hint;
  return make_active(v, sensor);
}

int send_command(CalibratorConfig& cfg) {
  CalibrationCommandKind kind;
  if (cfg.send == "start-new") kind = CALIBRATION_COMMAND_START_NEW;
  else if (cfg.send == "reset") kind = CALIBRATION_COMMAND_RESET;
  else if (cfg.send == "reload") kind = CALIBRATION_COMMAND_RELOAD;
  else {
    spdlog::error("--send: expected start-new, reset or reload, got '{}'", cfg.send);
    return kExitUsage;
  }
  dds::Participant p(component::participant_config(cfg.common));
  auto& w = p.create_writer(p.topic<CalibrationCommandPubSubType>(dds::topics::kCalibrationCommand),
                            p.writer_qos("ecompass.command.writer"));
  // Wait briefly for calibrators to match, so the command is not sent into the void.
  eprosima::fastdds::dds::PublicationMatchedStatus st;
  for (int i = 0; i < 300 && !component::shutdown_requested(); ++i) {
    w.get_publication_matched_status(st);
    if (st.current_count > 0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (st.current_count == 0) {
    spdlog::error("no calibrator listening on domain {}", p.config().domain_id);
    return kExitFailure;
  }
  CalibrationCommand c;
  dds::assign_bounded(c.sensor_id(), cfg.common.sensor_id, "sensor_id");
  c.stamp(dds::to_stamp(dds::wall_clock_ns()));
  c.command(kind);
  w.write(&c);
  w.wait_for_acknowledgments(eprosima::fastrtps::Duration_t(3, 0));
  spdlog::info("sent '{}' to {} calibrator(s)", cfg.send, st.current_count);
  return kExitOk;
}

int run_calibrator(CalibratorConfig& cfg) {
  // --send is an operator's command, not the calibrator: it runs as the tools identity, whose
  // permissions allow publishing commands (the calibrator's only allow reading them).
  component::finalize(cfg.common, "calibrator", cfg.send.empty() ? "" : "tools");
  if (!cfg.send.empty()) return send_command(cfg);
  const std::string& sensor = cfg.common.sensor_id;
  if (cfg.state.empty()) cfg.state = default_state_path(sensor);
  if (auto dir = std::filesystem::path(cfg.state).parent_path(); !dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) {
      spdlog::error("--state {}: cannot create directory {}: {}", cfg.state, dir.string(), ec.message());
      return kExitFailure;
    }
  }

  OnlineCalibrator::Params params;
  OnlineCalibrator calibrator(params);
  ActiveCalibration active;
  std::uint64_t calibration_seq = 0;
  const bool fixed = !cfg.fixed.empty();
  if (fixed) {
    std::string error;
    auto f = load_calibration_json(cfg.fixed, error);
    if (!f) {
      spdlog::error("{}", error);
      return kExitFailure;
    }
    active = from_file(*f, sensor);
    calibration_seq = 1;
    spdlog::info("fixed calibration from {} (refits off)", cfg.fixed);
  } else if (cfg.reset) {
    spdlog::info("--reset: starting with no calibration; {} will be replaced", cfg.state);
  } else {
    std::string message;
    calibrator = load_calibrator_state(cfg.state, params, message);
    if (!message.empty()) spdlog::warn("{}", message);
    if (calibrator.current()) {
      // The accepted count in the state file is the calibration's sequence: it continues.
      calibration_seq = std::max<std::uint64_t>(1, calibrator.progress().accepted);
      active = from_online(*calibrator.current(), sensor, calibration_seq);
      spdlog::info("resumed calibration #{} from {}", calibration_seq, cfg.state);
    }
  }

  dds::DataCallback on_data;  // outlives the readers (declared before the participant)
  dds::Participant p(component::participant_config(cfg.common));
  const auto sample_qos = p.reader_qos("ecompass.sample.reader");
  // Topics now, readers once the handler is bound (below; DataCallback: order).
  auto& mag_topic = p.topic<MagSamplePubSubType>(dds::topics::kRawMag);
  auto& accel_topic = p.topic<AccelSamplePubSubType>(dds::topics::kRawAccel);
  auto& command_topic = p.topic<CalibrationCommandPubSubType>(dds::topics::kCalibrationCommand);
  auto& cal_writer = p.create_writer(p.topic<MagCalibrationPubSubType>(dds::topics::kCalibrationMag),
                                     p.writer_qos("ecompass.calibration.writer"));
  auto& out_writer = p.create_writer(
      p.topic<CalibratedMagSamplePubSubType>(dds::topics::kCalibratedMag),
      p.writer_qos("ecompass.sample.writer"));
  component::StatusReporter status(p, cfg.common.component_id, COMPONENT_CALIBRATOR, sensor);

  std::uint64_t mag_in = 0, accel_in = 0, out = 0, kept = 0, dropped = 0, commands = 0,
                saves = 0, save_errors = 0;
  bool dirty = false;
  auto save = [&] {
    if (fixed) return;
    if (auto err = save_calibrator_state(cfg.state, calibrator); !err.empty()) {
      ++save_errors;
      spdlog::error("{}", err);
    } else {
      ++saves;
      dirty = false;
    }
  };
  auto publish_calibration = [&] {
    if (!active.valid) return;
    cal_writer.write(&active.sample);
    spdlog::info("calibration #{}: hard iron ({:.2f}, {:.2f}, {:.2f}) uT, field {:.2f} uT, fit error "
                 "{:.2f}%, coverage {:.0f}%, heading sigma {:.2f} deg",
                 active.sample.seq(), active.hard_iron.x(), active.hard_iron.y(), active.hard_iron.z(),
                 active.sample.field_uT(), active.sample.fit_error_pct(),
                 active.sample.coverage_pct(), active.sample.heading_uncertainty_deg());
  };
  publish_calibration();

  // Recent accelerometer samples, to pair each magnetometer sample with gravity (dip constraint).
  std::deque<std::pair<std::int64_t, Eigen::Vector3d>> accels;
  auto counters = [&] {
    const auto pr = calibrator.progress();
    return component::Counters{{"mag_in", mag_in}, {"accel_in", accel_in}, {"calibrated_out", out},
                               {"kept", kept}, {"dropped", dropped}, {"refits", pr.refits},
                               {"accepted", pr.accepted}, {"rejected", pr.rejected},
                               {"commands", commands}, {"state_saves", saves},
                               {"state_save_errors", save_errors}};
  };
  auto detail = [&] {
    const auto pr = calibrator.progress();
    if (fixed) return std::string("fixed calibration from file");
    std::string d = fmt::format("{} coverage {:.0f}%, {} samples", active.valid ? "calibrated," : "calibrating:",
                                pr.coverage_pct, pr.samples);
    if (active.valid) d += fmt::format(", heading sigma {:.2f} deg", active.sample.heading_uncertainty_deg());
    return d;
  };

  component::RunBound bound(cfg.common);
  auto last_save = std::chrono::steady_clock::now();
  // Samples are corrected and re-published in Fast DDS's receive thread as they arrive (no
  // thread hand-off per sample); this thread saves the state and reports status.
  // Only the reader that has data is read (see DataCallback: lock order).
  auto take_samples = [&](eprosima::fastdds::dds::DataReader& r) {
    if (bound.done(out)) return;  // --samples / --duration reached: leave the rest unread
    const eprosima::fastdds::dds::TopicDescription* topic = r.get_topicdescription();
    eprosima::fastdds::dds::SampleInfo info;
    AccelSample a;
    while (topic == &accel_topic && r.take_next_sample(&a, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data || a.sensor_id().to_string() != sensor) continue;
      ++accel_in;
      accels.emplace_back(dds::to_ns(a.stamp()), dds::to_eigen(a.specific_force_mps2()));
      if (accels.size() > 64) accels.pop_front();
    }
    CalibrationCommand cmd;
    while (topic == &command_topic && r.take_next_sample(&cmd, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      if (cmd.sensor_id().size() != 0 && cmd.sensor_id().to_string() != sensor) continue;
      ++commands;
      if (fixed) {
        spdlog::warn("command ignored: running with a fixed calibration");
        continue;
      }
      if (cmd.command() == CALIBRATION_COMMAND_RESET) {
        calibrator.reset();
        active = {};
        spdlog::info("command: reset (no calibration)");
      } else if (cmd.command() == CALIBRATION_COMMAND_START_NEW) {
        // Keep using the current calibration until a new one is accepted.
        auto keep = calibrator.current();
        calibrator = OnlineCalibrator(params);
        spdlog::info("command: start a new calibration{}", keep ? " (current one stays until replaced)" : "");
      } else {
        std::string message;
        calibrator = load_calibrator_state(cfg.state, params, message);
        if (!message.empty()) spdlog::warn("{}", message);
        if (calibrator.current()) {
          active = from_online(*calibrator.current(), sensor, ++calibration_seq);
          publish_calibration();
        }
        spdlog::info("command: reloaded {}", cfg.state);
      }
      dirty = true;
      save();
    }
    MagSample m;
    while (topic == &mag_topic && r.take_next_sample(&m, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data || m.sensor_id().to_string() != sensor) continue;
      ++mag_in;
      const std::int64_t t = dds::to_ns(m.stamp());
      const Eigen::Vector3d raw = dds::to_eigen(m.field_uT());
      if (!fixed) {
        const Eigen::Vector3d* accel = nullptr;
        for (auto it = accels.rbegin(); it != accels.rend(); ++it) {
          if (std::abs(it->first - t) <= static_cast<std::int64_t>(cfg.accel_pairing_s * 1e9)) {
            accel = &it->second;
            break;
          }
        }
        const auto ev = calibrator.update(t, raw, accel);
        if (ev == OnlineCalibrator::Event::kDropped) ++dropped;
        else ++kept, dirty = true;
        if (ev == OnlineCalibrator::Event::kAccepted && calibrator.current()) {
          active = from_online(*calibrator.current(), sensor, ++calibration_seq);
          publish_calibration();
          save();
        }
      }
      CalibratedMagSample c;
      c.sensor_id(m.sensor_id());
      c.stamp(m.stamp());
      c.seq(m.seq());
      c.flags(m.flags() | (active.valid ? 0u : SAMPLE_FLAG_UNCALIBRATED));
      c.field_uT(dds::to_idl(active.valid ? active.apply(raw) : raw));
      c.calibration_sequence(active.valid ? active.sample.seq() : 0);
      out_writer.write(&c);
      ++out;
      if (bound.done(out)) break;
    }
  };
  auto binding = on_data.bind(take_samples);
  p.create_reader(mag_topic, sample_qos, on_data);
  p.create_reader(accel_topic, sample_qos, on_data);
  p.create_reader(command_topic, p.reader_qos("ecompass.command.reader"), on_data);

  for (;;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    // No reader call under this lock: the receive thread holds a reader's lock while it waits
    // for ours.
    std::lock_guard<std::mutex> lock(on_data.mutex());
    if (bound.done(out)) break;
    if (dirty && std::chrono::steady_clock::now() - last_save > std::chrono::duration<double>(cfg.save_period_s)) {
      save();
      last_save = std::chrono::steady_clock::now();
    }
    if (!status.due()) continue;  // progress() bins the whole buffer: only when reporting
    const auto pr = calibrator.progress();
    status.report(active.valid ? (active.sample.quality() == QUALITY_POOR ? HEALTH_WARNING : HEALTH_OK)
                               : HEALTH_WARNING,
                  detail(), fixed ? 100.0 : pr.coverage_pct, counters());
  }
  binding.unbind();  // the receive thread must be free while the writers wait for acknowledgments
  if (dirty) save();  // flush state on SIGINT/SIGTERM
  out_writer.wait_for_acknowledgments(eprosima::fastrtps::Duration_t(5, 0));
  cal_writer.wait_for_acknowledgments(eprosima::fastrtps::Duration_t(2, 0));
  status.report(HEALTH_STOPPED, "stopped; " + detail(), calibrator.progress().coverage_pct, counters(), true);
  spdlog::info("stopped: {} samples in, {} out, state {}", mag_in, out, fixed ? "not saved (fixed)" : cfg.state);
  return kExitOk;
}

}  // namespace

void add_calibrator_command(CLI::App& app, Command& command) {
  auto cfg = std::make_shared<CalibratorConfig>();
  auto* sub = app.add_subcommand("calibrator", "Online hard/soft-iron calibration over DDS");
  component::add_common_options(*sub, cfg->common);
  sub->add_option("--state", cfg->state, "State file (default $XDG_STATE_HOME/ecompass/calibrator-<sensor>.json)");
  sub->add_option("--calibration", cfg->fixed, "Use this fixed calibration JSON (from `ecompass calibrate`); no refits");
  sub->add_flag("--reset", cfg->reset, "Start with no calibration (ignore and replace the saved state)");
  sub->add_option("--send", cfg->send, "Send a command to running calibrators and exit: start-new|reset|reload");
  sub->add_option("--save-period", cfg->save_period_s, "Save the state at least this often while it changes, s")
      ->check(component::finite_in(0.01, 86400, "s"))
      ->capture_default_str();
  sub->callback([cfg, &command] { command.run = [cfg] { return run_calibrator(*cfg); }; });
}

}  // namespace ecompass::cli
