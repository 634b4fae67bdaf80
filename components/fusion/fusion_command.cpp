// `ecompass fusion`: subscribes to calibrated magnetometer, raw accelerometer and gyroscope
// samples of one sensor, aligns them by timestamp, runs the chosen filter (kf, ekf, ukf) and
// publishes ecompass/heading with EXCLUSIVE ownership (--strength; the strongest live instance
// owns each sensor_id, so a standby on another machine takes over when this one dies).
// An input that misses its deadline (no sample for --stale-after, or DDS deadline / liveliness
// lost) sets HEADING_FLAG_STALE_INPUT: the last estimate is republished flagged, never a
// prediction made up without data.
//
// Status counters: mag_in, accel_in, gyro_in, headings_out, late_samples, deadline_missed,
// liveliness_lost, stale_events.
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <spdlog/spdlog.h>

#include <cmath>
#include <thread>

#include "commands.hpp"
#include "ecompass.h"
#include "ecompassPubSubTypes.h"
#include "ecompass/component/common_options.hpp"
#include "ecompass/component/option_checks.hpp"
#include "ecompass/component/status_reporter.hpp"
#include "ecompass/dds/bounded.hpp"
#include "ecompass/dds/data_callback.hpp"
#include "ecompass/dds/participant.hpp"
#include "ecompass/dds/time.hpp"
#include "ecompass/dds/topics.hpp"
#include "ecompass/fusion/attitude_estimator.hpp"
#include "ecompass/fusion/world_magnetic_model.hpp"
#include "sample_aligner.hpp"

namespace ecompass::cli {

namespace {

using fusion_component::Input;

struct FusionConfig {
  component::CommonOptions common;
  std::string filter = "ekf";
  double declination_deg = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> position;  // lat, lon, height_m
  int strength = 100;
  double align_window_s = 0.5;
  double stale_after_s = 0.5;
};

struct InputWatch {
  const char* name;
  bool seen = false;
  bool stale = false;
  std::chrono::steady_clock::time_point last{};
  std::uint64_t count = 0;
};

int run_fusion(FusionConfig& cfg) {
  component::finalize(cfg.common, "fusion");
  const std::string& sensor = cfg.common.sensor_id;
  auto kind = fusion::parse_filter_kind(cfg.filter);
  if (!kind) {
    spdlog::error("--filter: expected kf, ekf or ukf, got '{}'", cfg.filter);
    return kExitUsage;
  }
  fusion::AttitudeEstimatorParams params;
  params.filter = *kind;
  fusion::AttitudeEstimator estimator(params);
  if (!std::isnan(cfg.declination_deg)) estimator.set_declination_deg(cfg.declination_deg);
  if (!cfg.position.empty()) {
    if (cfg.position.size() != 3 || std::abs(cfg.position[0]) > 90.0 || std::abs(cfg.position[1]) > 360.0 ||
        cfg.position[2] < -11000.0 || cfg.position[2] > 1e5) {
      spdlog::error("--position: expected LAT LON HEIGHT_M with latitude in [-90, 90] deg, longitude in "
                    "[-360, 360] deg, height in [-11000, 100000] m");
      return kExitUsage;
    }
    std::string error;
    auto wmm = fusion::WorldMagneticModel::load(error);
    if (!wmm) {
      spdlog::error("{}", error);
      return kExitFailure;
    }
    const double year = fusion::decimal_year_from_unix_ns(dds::wall_clock_ns());
    const double d = estimator.set_position(*wmm, cfg.position[0], cfg.position[1], cfg.position[2], year);
    spdlog::info("declination {:.2f} deg from {} at ({}, {}, {} m), {:.2f}", d, wmm->description(),
                 cfg.position[0], cfg.position[1], cfg.position[2], year);
  }

  dds::DataCallback on_data;  // outlives the readers (declared before the participant)
  dds::Participant p(component::participant_config(cfg.common));
  const auto sample_qos = p.reader_qos("ecompass.sample.reader");
  // Topics now, readers once the handler is bound (below; DataCallback: order).
  auto& mag_topic = p.topic<CalibratedMagSamplePubSubType>(dds::topics::kCalibratedMag);
  auto& accel_topic = p.topic<AccelSamplePubSubType>(dds::topics::kRawAccel);
  auto& gyro_topic = p.topic<GyroSamplePubSubType>(dds::topics::kRawGyro);
  auto& cal_topic = p.topic<MagCalibrationPubSubType>(dds::topics::kCalibrationMag);
  auto wqos = p.writer_qos("ecompass.heading.writer");
  wqos.ownership_strength().value = static_cast<uint32_t>(cfg.strength);
  auto& heading_writer = p.create_writer(p.topic<HeadingPubSubType>(dds::topics::kHeading), wqos);
  component::StatusReporter status(p, cfg.common.component_id, COMPONENT_FUSION, sensor);
  spdlog::info("fusing sensor '{}' with {} (ownership strength {}) on domain {}", sensor,
               fusion::to_string(*kind), cfg.strength, p.config().domain_id);

  fusion_component::SampleAligner aligner(std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(cfg.align_window_s)));
  InputWatch watch[3] = {{"gyro"}, {"accel"}, {"mag"}};
  std::uint64_t headings = 0, deadline_missed = 0, liveliness_lost = 0, stale_events = 0;
  std::uint64_t heading_seq = 0;
  bool uncalibrated = false;
  std::int64_t current_stamp = INT64_MIN;
  Heading last{};
  bool have_last = false;

  auto write_heading = [&](std::uint32_t extra_flags) {
    const auto e = estimator.estimate();
    if (!e.valid) return;
    Heading h;
    dds::assign_bounded(h.sensor_id(), sensor, "sensor_id");
    h.stamp(dds::to_stamp(e.stamp_ns));
    h.seq(heading_seq++);
    h.magnetic_heading_deg(e.magnetic_heading_deg);
    h.true_heading_deg(e.true_heading_deg);
    h.declination_deg(e.declination_deg);
    h.roll_deg(e.roll_deg);
    h.pitch_deg(e.pitch_deg);
    h.orientation(dds::to_idl(e.orientation));
    h.heading_sigma_deg(e.heading_sigma_deg);
    h.roll_sigma_deg(e.roll_sigma_deg);
    h.pitch_sigma_deg(e.pitch_sigma_deg);
    h.status_flags(e.flags | extra_flags | (uncalibrated ? HEADING_FLAG_UNCALIBRATED : 0u));
    h.filter(static_cast<FilterKind>(static_cast<int>(e.filter)));
    dds::assign_bounded(h.producer(), cfg.common.component_id, "producer");
    heading_writer.write(&h);
    last = h;
    have_last = true;
    ++headings;
  };
  auto stale_flags = [&] {
    for (const auto& w : watch) {
      if (w.stale) return static_cast<std::uint32_t>(HEADING_FLAG_STALE_INPUT);
    }
    return 0u;
  };
  // One heading per time step, written as soon as every sample of its stamp went into the
  // filter: at the next stamp, or when the aligner's watermark says the step is complete.
  bool current_written = true;
  auto feed = [&](const fusion_component::AlignedSample& s) {
    if (s.stamp_ns != current_stamp && !current_written) write_heading(stale_flags());
    if (s.stamp_ns != current_stamp) current_written = false;
    current_stamp = s.stamp_ns;
    switch (s.input) {
      case Input::kGyro: estimator.update_gyro(s.stamp_ns, s.value); break;
      case Input::kAccel: estimator.update_accel(s.stamp_ns, s.value); break;
      case Input::kMag: estimator.update_mag(s.stamp_ns, s.value); break;
    }
  };
  auto arrived = [&](Input in) {
    auto& w = watch[static_cast<int>(in)];
    w.seen = true;
    w.last = std::chrono::steady_clock::now();
    ++w.count;
    if (w.stale) {
      w.stale = false;
      spdlog::info("input {} is back", w.name);
    }
  };

  component::RunBound bound(cfg.common);
  const auto stale_after = std::chrono::duration<double>(cfg.stale_after_s);
  auto last_stale_publish = std::chrono::steady_clock::now();
  // Samples are filtered and the heading written in Fast DDS's receive thread, as they arrive
  // (latency is one hop, no thread hand-off); this thread does the periodic checks. Only the
  // reader that has data is read (see DataCallback: lock order).
  auto take_samples = [&](eprosima::fastdds::dds::DataReader& r) {
    if (bound.done(headings)) return;  // --samples / --duration reached: leave the rest unread
    const eprosima::fastdds::dds::TopicDescription* topic = r.get_topicdescription();
    eprosima::fastdds::dds::SampleInfo info;
    MagCalibration cal;
    while (topic == &cal_topic && r.take_next_sample(&cal, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data || cal.sensor_id().to_string() != sensor) continue;
      estimator.set_magnetic_reference(cal.field_uT(), cal.dip_deg());
      spdlog::info("calibration #{}: reference field {:.2f} uT, dip {:.1f} deg", cal.seq(),
                   cal.field_uT(), cal.dip_deg());
    }
    GyroSample g;
    while (topic == &gyro_topic && r.take_next_sample(&g, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data || g.sensor_id().to_string() != sensor) continue;
      arrived(Input::kGyro);
      if (!aligner.push(dds::to_ns(g.stamp()), Input::kGyro, dds::to_eigen(g.angular_rate_radps()))) continue;
    }
    AccelSample a;
    while (topic == &accel_topic && r.take_next_sample(&a, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data || a.sensor_id().to_string() != sensor) continue;
      arrived(Input::kAccel);
      aligner.push(dds::to_ns(a.stamp()), Input::kAccel, dds::to_eigen(a.specific_force_mps2()));
    }
    CalibratedMagSample m;
    while (topic == &mag_topic && r.take_next_sample(&m, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data || m.sensor_id().to_string() != sensor) continue;
      arrived(Input::kMag);
      const bool unc = (m.flags() & SAMPLE_FLAG_UNCALIBRATED) != 0;
      if (unc != uncalibrated) {
        uncalibrated = unc;
        estimator.set_mag_calibrated(!unc);
      }
      aligner.push(dds::to_ns(m.stamp()), Input::kMag, dds::to_eigen(m.field_uT()));
    }
    if (aligner.release(feed) >= current_stamp && !current_written) {
      write_heading(stale_flags());
      current_written = true;
    }
  };
  auto binding = on_data.bind(take_samples);
  auto& mag_reader = p.create_reader(mag_topic, sample_qos, on_data);
  auto& accel_reader = p.create_reader(accel_topic, sample_qos, on_data);
  auto& gyro_reader = p.create_reader(gyro_topic, sample_qos, on_data);
  p.create_reader(cal_topic, p.reader_qos("ecompass.calibration.reader"), on_data);

  for (;;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    // What DDS itself reports, where the QoS profiles ask it to watch deadline and liveliness.
    // Read before taking the handler's lock: the receive thread holds a reader's lock while it
    // waits for ours, so no reader call may happen under it.
    eprosima::fastdds::dds::DataReader* readers[3] = {&gyro_reader, &accel_reader, &mag_reader};
    bool lost_liveliness[3] = {};
    std::uint64_t missed = 0;
    for (int i = 0; i < 3; ++i) {
      eprosima::fastdds::dds::RequestedDeadlineMissedStatus dm;
      eprosima::fastdds::dds::LivelinessChangedStatus lc;
      readers[i]->get_requested_deadline_missed_status(dm);
      missed += static_cast<std::uint64_t>(dm.total_count_change);
      readers[i]->get_liveliness_changed_status(lc);
      lost_liveliness[i] = lc.not_alive_count_change > 0 && lc.alive_count == 0;
    }
    std::lock_guard<std::mutex> lock(on_data.mutex());
    if (bound.done(headings)) break;
    // Staleness: local arrival gaps (the deadline) or lost liveliness.
    deadline_missed += missed;
    const auto now = std::chrono::steady_clock::now();
    bool newly_stale = false;
    for (int i = 0; i < 3; ++i) {
      const bool lost = lost_liveliness[i];
      if (lost) ++liveliness_lost;
      auto& w = watch[i];
      if (w.seen && !w.stale && (lost || now - w.last > stale_after)) {
        w.stale = true;
        newly_stale = true;
        ++stale_events;
        spdlog::warn("input {} is stale ({})", w.name, lost ? "writer liveliness lost" : "deadline missed");
      }
    }
    if (stale_flags() && have_last &&
        (newly_stale || now - last_stale_publish > stale_after)) {
      // The newest real estimate, flagged. No flush of the aligner: a false alarm on a loaded
      // host would release the live inputs ahead of a slower one whose samples are then late
      // and dropped; a truly silent input stops holding the others back after --align-window.
      Heading h = last;
      h.seq(heading_seq++);
      h.status_flags(h.status_flags() | HEADING_FLAG_STALE_INPUT);
      heading_writer.write(&h);
      ++headings;
      last_stale_publish = now;
    }
    std::string stale_names;
    for (const auto& w : watch) {
      if (w.stale) stale_names += std::string(stale_names.empty() ? "" : ",") + w.name;
    }
    if (!status.due()) continue;
    const auto e = estimator.estimate();
    status.report(stale_names.empty() ? (e.valid ? HEALTH_OK : HEALTH_WARNING) : HEALTH_ERROR,
                  stale_names.empty()
                      ? (e.valid ? fmt::format("heading {:.1f} deg +-{:.2f}", e.magnetic_heading_deg, e.heading_sigma_deg)
                                 : std::string("waiting for samples"))
                      : "stale input: " + stale_names,
                  std::numeric_limits<double>::quiet_NaN(),
                  {{"mag_in", watch[2].count}, {"accel_in", watch[1].count}, {"gyro_in", watch[0].count},
                   {"headings_out", headings}, {"late_samples", aligner.late()},
                   {"deadline_missed", deadline_missed}, {"liveliness_lost", liveliness_lost},
                   {"stale_events", stale_events}});
  }
  binding.unbind();  // the receive thread must be free while the writer waits for acknowledgments
  aligner.release(feed, true);
  if (!current_written) write_heading(stale_flags());
  heading_writer.wait_for_acknowledgments(eprosima::fastrtps::Duration_t(3, 0));
  status.report(HEALTH_STOPPED, "stopped", std::numeric_limits<double>::quiet_NaN(),
                {{"headings_out", headings}}, true);
  spdlog::info("stopped: {} headings published", headings);
  return kExitOk;
}

}  // namespace

void add_fusion_command(CLI::App& app, Command& command) {
  auto cfg = std::make_shared<FusionConfig>();
  auto* sub = app.add_subcommand("fusion", "Tilt-compensated, Kalman-filtered heading over DDS");
  component::add_common_options(*sub, cfg->common);
  sub->add_option("--filter", cfg->filter, "kf | ekf | ukf")->capture_default_str();
  sub->add_option("--declination-deg", cfg->declination_deg, "Magnetic declination, east positive")
      ->check(component::finite_in(-180, 180, "deg"));
  sub->add_option("--position", cfg->position, "LAT LON HEIGHT_M: declination from the World Magnetic Model")
      ->check(component::finite_in(-1e6, 1e6))
      ->expected(3);
  sub->add_option("--strength", cfg->strength, "Ownership strength of ecompass/heading (highest live wins)")
      ->capture_default_str();
  sub->add_option("--align-window", cfg->align_window_s, "An input silent this long (wall time) stops holding the others back in time alignment, s")
      ->check(component::finite_in(0.001, 60, "s"))->capture_default_str();
  sub->add_option("--stale-after", cfg->stale_after_s, "An input silent this long is stale, s")
      ->check(component::finite_in(0.001, 3600, "s"))
      ->capture_default_str();
  sub->callback([cfg, &command] { command.run = [cfg] { return run_fusion(*cfg); }; });
}

}  // namespace ecompass::cli
