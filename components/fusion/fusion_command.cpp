// `ecompass fusion`: one process fuses every sensor module on the domain (or only --sensor-id):
// calibrated magnetometer, raw accelerometer and gyroscope samples (from ecompass/raw/accel and
// raw/gyro, or one ecompass/raw/imu sample for both: `reader --imu-topic`) go to a FusionCore per
// sensor_id (fusion/fusion_core.hpp: alignment, input checks, staleness, estimator, flags),
// made on the sensor's first sample; its headings are published on ecompass/heading with
// EXCLUSIVE ownership (--strength; ownership is per sensor_id, so a standby on another machine
// takes over each sensor when this one dies). This file is wiring: options -> participant ->
// typed readers and writer -> cores.
// An input that misses its deadline (no sample for --stale-after, or DDS liveliness lost) sets
// HEADING_FLAG_STALE_INPUT: the last estimate is republished flagged, never a prediction made up
// without data. With --sensor-id the readers are content-filtered to that sensor, so the
// writers do not send this process the other modules' samples.
//
// --ros2: the same headings also as ROS 2 messages (components/ros2): rt/ecompass/imu
// (orientation from the estimate, angular velocity and linear acceleration from the newest
// accepted gyro and accel samples), rt/ecompass/heading, and every accepted calibrated
// magnetometer sample on rt/ecompass/mag (uncalibrated ones are not: the reader's --ros2 has
// those on mag_raw).
//
// Status counters (summed over the sensors served): mag_in, accel_in, gyro_in, headings_out,
// headings_withheld (computed from a sample that came seconds late, component/late_delivery.hpp:
// not written, so that a fusion resumed after a stall does not retake the heading with its
// backlog), late_samples, deadline_missed, liveliness_lost, stale_events, filter_resets, saturated,
// sensors, imu_duplicates (accelerometer and gyroscope samples, each counted, that came on both
// raw/accel+gyro and raw/imu and were taken once), and
// refusals: non_finite, value_out_of_range, time_out_of_range, time_not_increasing,
// time_in_future, other_sensor, bad_sensor_id, sensors_refused, bad_calibration.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <limits>
#include <memory>
#include <optional>
#include <thread>

#include "commands.hpp"
#include "ecompass.h"
#include "ecompass/component/common_options.hpp"
#include "ecompass/component/imu_source.hpp"
#include "ecompass/component/late_delivery.hpp"
#include "ecompass/component/option_checks.hpp"
#include "ecompass/component/status_reporter.hpp"
#include "ecompass/dds/bounded.hpp"
#include "ecompass/dds/participant.hpp"
#include "ecompass/dds/refusal_counters.hpp"
#include "ecompass/dds/sensor_table.hpp"
#include "ecompass/dds/subscription.hpp"
#include "ecompass/dds/time.hpp"
#include "ecompass/dds/topic_spec.hpp"
#include "ecompass/fusion/fusion_core.hpp"
#include "ecompass/fusion/world_magnetic_model.hpp"
#include "ecompassPubSubTypes.h"
#include "param_options.hpp"
#include "ros2_publisher.hpp"
#include "sim_field.hpp"

namespace ecompass::cli {

namespace {

using eprosima::fastdds::dds::DataReader;
using eprosima::fastdds::dds::InstanceHandle_t;
using eprosima::fastdds::dds::SampleInfo;
using fusion::Input;
using ImuVia = component::ImuSourceSelector::Via;

// The input readers: one per Input (indexed by it), and ecompass/raw/imu's (null if it could not
// be made).
inline constexpr std::size_t kInputReaders = 4;
inline constexpr std::size_t kImuReader = 3;
using InputReaders = std::array<DataReader*, kInputReaders>;

component::ImuSourceSelector::Part part_of(Input input) {
  return input == Input::kGyro ? component::ImuSourceSelector::Part::kGyro
                               : component::ImuSourceSelector::Part::kAccel;
}

struct FusionConfig {
  component::CommonOptions common;
  bool restricted = false;  // --sensor-id given: serve that sensor only
  std::string filter = "ekf";
  double declination_deg = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> position;  // lat, lon, height_m
  int strength = 100;
  double align_window_s = 0.5;
  double stale_after_s = 0.5;
  std::size_t max_sensors = 64;
  std::vector<std::string> params;  // --param NAME=VALUE
  ros2::Ros2Options ros2;
};

// How every core is set up: its parameters and, with --position, the field model.
struct CoreSetup {
  fusion::FusionCoreParams params;
  std::shared_ptr<fusion::WorldMagneticModel> wmm;
  std::vector<double> position;
};

Heading to_heading(const fusion::AttitudeEstimate& e, std::uint32_t flags,
                   const std::string& sensor, std::uint64_t seq, const std::string& producer) {
  Heading h;
  dds::assign_prechecked(h.sensor_id(), sensor, "sensor_id");
  h.stamp(dds::to_stamp(e.stamp_ns));
  h.seq(seq);
  h.magnetic_heading_deg(e.magnetic_heading_deg);
  h.true_heading_deg(e.true_heading_deg);
  h.declination_deg(e.declination_deg);
  h.roll_deg(e.roll_deg);
  h.pitch_deg(e.pitch_deg);
  h.orientation(dds::to_idl(e.orientation));
  h.heading_sigma_deg(e.heading_sigma_deg);
  h.roll_sigma_deg(e.roll_sigma_deg);
  h.pitch_sigma_deg(e.pitch_sigma_deg);
  h.status_flags(flags);
  h.filter(static_cast<FilterKind>(static_cast<int>(e.filter)));
  dds::assign_prechecked(h.producer(), producer, "producer");
  return h;
}

// One sensor's fusion: its core and what its headings carry on the wire.
struct SensorFusion {
  // `written` counts the headings of every sensor (the --samples bound).
  SensorFusion(const std::string& sensor, const CoreSetup& setup,
               eprosima::fastdds::dds::DataWriter& writer, const std::string& producer,
               std::uint64_t& written, ros2::Ros2Publisher* ros2_out)
      : ros(ros2_out),
        core(
            setup.params,
            [this, sensor, &writer, producer, &written](const fusion::AttitudeEstimate& e,
                                                        std::uint32_t flags) {
              // An instant a late sample belongs to: long past, it would take the ownership back
              // (the aligner may release it with a later, fresh sample: hence by stamp).
              if (e.stamp_ns <= late_up_to_ns) {
                if (withheld_in_a_row++ == 0)
                  spdlog::warn(
                      "{}: inputs arrive late (was this process stopped?): their headings are "
                      "withheld until the inputs are fresh again",
                      sensor);
                ++withheld;
                return;
              }
              withheld_in_a_row = 0;
              Heading h = to_heading(e, flags, sensor, seq++, producer);
              writer.write(&h);
              ++written;
              if (ros == nullptr) return;
              ros->publish(sensor, ros_inputs.imu(e));
              ros->publish(sensor, ros2::heading_content(e));
            },
            [sensor](bool warning, const std::string& text) {
              if (warning)
                spdlog::warn("{}: {}", sensor, text);
              else
                spdlog::info("{}: {}", sensor, text);
            }) {
    if (setup.wmm) {
      const auto& p = setup.position;
      core.estimator().set_position(*setup.wmm, p[0], p[1], p[2],
                                    fusion::decimal_year_from_unix_ns(dds::wall_clock_ns()));
    }
  }
  // An accepted input sample, for the ROS 2 messages (before release(): the heading it
  // completes carries it).
  void to_ros(const std::string& sensor, Input input, std::int64_t stamp_ns,
              const Eigen::Vector3d& value, bool calibrated) {
    if (input == Input::kGyro) ros_inputs.set_gyro(stamp_ns, value);
    if (input == Input::kAccel) ros_inputs.set_accel(stamp_ns, value);
    if (input == Input::kMag && calibrated)
      ros->publish(sensor, ros2::mag_content(stamp_ns, value));
  }
  ros2::Ros2Publisher* ros;  // null without --ros2
  ros2::ImuInputs ros_inputs;
  fusion::FusionCore core;
  std::uint64_t seq = 0;
  std::array<InstanceHandle_t, 3> writer_of{};  // the DDS writer of each input's newest sample
  component::ImuSourceSelector imu_source;      // accel + gyro from raw/accel+gyro or raw/imu
  // Whether each input's samples come late (component/late_delivery.hpp), the stamp of the
  // newest that did (no heading of an instant up to it is written), and the headings withheld.
  std::array<component::LateDelivery, 3> delivery{};
  std::int64_t late_up_to_ns = std::numeric_limits<std::int64_t>::min();
  std::uint64_t withheld = 0, withheld_in_a_row = 0;
};

// The process's sensors and the counters that belong to none of them.
struct FusionState {
  dds::SensorTable<SensorFusion> sensors;
  const std::uint64_t* written;  // headings of every sensor
  const ros2::Ros2Publisher* ros = nullptr;
  std::uint64_t deadline_missed = 0, liveliness_lost = 0, bad_calibration = 0;

  std::uint64_t headings() const { return *written; }
  component::Counters counters() {
    fusion::FusionCounters c;
    std::uint64_t imu_duplicates = 0, withheld = 0;
    sensors.for_each([&](const std::string&, SensorFusion& s) {
      c += s.core.counters();
      imu_duplicates += s.imu_source.duplicates();
      withheld += s.withheld;
    });
    component::Counters out{{"mag_in", c.in[2]},
                            {"accel_in", c.in[1]},
                            {"gyro_in", c.in[0]},
                            {"headings_out", c.headings_out},
                            {"headings_withheld", withheld},
                            {"late_samples", c.late_samples},
                            {"deadline_missed", deadline_missed},
                            {"liveliness_lost", liveliness_lost},
                            {"stale_events", c.stale_events},
                            {"filter_resets", c.filter_resets},
                            {"saturated", c.saturated},
                            {"sensors", sensors.size()},
                            {"bad_calibration", bad_calibration},
                            {"imu_duplicates", imu_duplicates}};
    dds::add_refusal_counters(c.rejected, sensors.counters(), out);
    if (ros != nullptr) ros->add_counters(out);
    return out;
  }
};

// Health and detail: one sensor as it always read; several summarised.
std::pair<Health, std::string> describe(FusionState& state) {
  std::string stale;
  std::size_t valid = 0;
  std::string one;
  state.sensors.for_each([&](const std::string& id, SensorFusion& s) {
    if (s.core.any_stale())
      stale += (stale.empty() ? "" : " ") + id + "(" + s.core.stale_inputs() + ")";
    const auto e = s.core.estimate();
    if (e.valid) ++valid;
    one = e.valid ? fmt::format("heading {:.1f} deg +-{:.2f}", e.magnetic_heading_deg,
                                e.heading_sigma_deg)
                  : "waiting for samples";
    if (s.core.any_stale()) one = "stale input: " + s.core.stale_inputs();
  });
  const std::size_t n = state.sensors.size();
  const Health health =
      !stale.empty() ? HEALTH_ERROR : (valid == n && n > 0 ? HEALTH_OK : HEALTH_WARNING);
  if (n == 0) return {HEALTH_WARNING, "waiting for samples"};
  if (n == 1) return {health, one};
  return {health, fmt::format("{} sensors, {} with a heading{}", n, valid,
                              stale.empty() ? "" : "; stale: " + stale)};
}

// The cores' parameters from the options, or the usage error in them.
Expected<CoreSetup> core_setup(const FusionConfig& cfg) {
  CoreSetup setup;
  auto kind = fusion::parse_filter_kind(cfg.filter);
  if (!kind) return Unexpected("--filter: expected kf, ekf or ukf, got '" + cfg.filter + "'");
  setup.params.estimator.filter = *kind;
  if (const std::string err = fusion::apply_estimator_params(setup.params.estimator, cfg.params);
      !err.empty())
    return Unexpected(err);
  setup.params.estimator.declination_deg = cfg.declination_deg;
  setup.params.align_window_s = cfg.align_window_s;
  setup.params.stale_after_s = cfg.stale_after_s;
  if (cfg.position.empty()) return setup;
  // Both would mean two declinations; the model's replaced the option's without a word.
  if (std::isfinite(cfg.declination_deg))
    return Unexpected(
        "--declination-deg and --position: give one (the World Magnetic Model "
        "gives the declination at the position)");
  if (const auto where = cli::position_from(cfg.position, "--position"); !where)
    return Unexpected(where.error());
  setup.position = cfg.position;
  return setup;
}

// With --position: the field model, and the declination it gives there now (logged).
Expected<void> load_field_model(CoreSetup& setup) {
  if (setup.position.empty()) return {};
  auto wmm = fusion::WorldMagneticModel::load();
  if (!wmm) return Unexpected(wmm.error());
  setup.wmm = std::make_shared<fusion::WorldMagneticModel>(std::move(*wmm));
  const auto& p = setup.position;
  const double year = fusion::decimal_year_from_unix_ns(dds::wall_clock_ns());
  fusion::AttitudeEstimator probe(setup.params.estimator);
  const double d = probe.set_position(*setup.wmm, p[0], p[1], p[2], year);
  spdlog::info("declination {:.2f} deg from {} at ({}, {}, {} m), {:.2f}", d,
               setup.wmm->description(), p[0], p[1], p[2], year);
  // The model's own zones (WMM2025 report): below 2000 nT of horizontal field a compass is
  // unreliable and the declination with it ("blackout zone"), below 6000 nT degraded.
  const double h = setup.wmm->field(year, p[0], p[1], p[2]).horizontal_nT;
  if (h < 6000.0)
    spdlog::warn(
        "the horizontal field there is {:.0f} nT, in the model's {} zone (below {} nT): "
        "magnetic heading and declination are {} there",
        h, h < 2000.0 ? "blackout" : "caution", h < 2000.0 ? 2000 : 6000,
        h < 2000.0 ? "unreliable" : "degraded");
  return {};
}

// One input sample into its sensor's core (released by the caller). An accelerometer or
// gyroscope sample goes through the sensor's ImuSourceSelector (`via` its topic): each instant
// once, and only an accepted one moves the choice.
void push(SensorFusion& s, const std::string& sensor, Input input, std::int64_t stamp_ns,
          const Eigen::Vector3d& value, bool calibrated, const SampleInfo& info,
          std::uint32_t flags, std::optional<ImuVia> via = std::nullopt) {
  if (via && !s.imu_source.wanted(*via, part_of(input), stamp_ns)) return;
  const auto i = static_cast<std::size_t>(input);
  if (s.writer_of[i] != info.publication_handle) s.delivery[i].reset();
  s.writer_of[i] = info.publication_handle;
  if (s.delivery[i].late(info.source_timestamp.to_ns(), info.reception_timestamp.to_ns()))
    s.late_up_to_ns = std::max(s.late_up_to_ns, stamp_ns);
  const auto verdict =
      s.core.push({input, stamp_ns, value, calibrated, (flags & SAMPLE_FLAG_SATURATED) != 0},
                  dds::wall_clock_ns());
  if (verdict != fusion::InputVerdict::kAccepted) return;
  if (via) s.imu_source.accepted(*via, part_of(input), stamp_ns);
  if (s.ros != nullptr) s.to_ros(sensor, input, stamp_ns, value, calibrated);
}

// A sample of one input for its sensor's core; the batch is released at once (one hop).
template <typename Sample>
void route(FusionState& state, const Sample& m, const SampleInfo& info, Input input,
           const Eigen::Vector3d& value, bool calibrated = true) {
  const std::string sensor = m.sensor_id().to_string();
  SensorFusion* s = state.sensors.get(sensor);
  if (s == nullptr) return;
  const std::int64_t stamp_ns = dds::to_ns_checked(m.stamp());
  const auto via = input == Input::kMag ? std::nullopt : std::optional(ImuVia::kSeparate);
  push(*s, sensor, input, stamp_ns, value, calibrated, info, m.flags(), via);
  s->core.release();
}

// An ecompass/raw/imu sample: its accelerometer and gyroscope parts, then one release.
void route_imu(FusionState& state, const ImuSample& m, const SampleInfo& info) {
  const std::string sensor = m.sensor_id().to_string();
  SensorFusion* s = state.sensors.get(sensor);
  if (s == nullptr) return;
  const std::int64_t stamp_ns = dds::to_ns_checked(m.stamp());
  const auto part = [&](Input input, std::uint32_t flags, const Vector3& value) {
    if ((flags & SAMPLE_FLAG_ABSENT) != 0) return;
    push(*s, sensor, input, stamp_ns, dds::to_eigen(value), true, info, flags, ImuVia::kCombined);
  };
  part(Input::kAccel, m.accel_flags(), m.specific_force_mps2());
  part(Input::kGyro, m.gyro_flags(), m.angular_rate_radps());
  s->core.release();
}

void subscribe(dds::Subscriptions& subs, dds::Participant& p, FusionState& state,
               const component::RunBound& bound, const std::string& only, InputReaders& readers) {
  // Once --samples / --duration is reached, leave the rest unread. (A copy in each handler: they
  // outlive this function.)
  auto open = [&state, &bound] { return !bound.done(state.headings()); };
  readers[2] = &subs.add(
      p, dds::specs::kCalibratedMag,
      [&, open](const CalibratedMagSample& m, const SampleInfo& i) {
        route(state, m, i, Input::kMag, dds::to_eigen(m.field_uT()),
              (m.flags() & SAMPLE_FLAG_UNCALIBRATED) == 0);
        return open();
      },
      only);
  readers[1] = &subs.add(
      p, dds::specs::kRawAccel,
      [&, open](const AccelSample& a, const SampleInfo& i) {
        route(state, a, i, Input::kAccel, dds::to_eigen(a.specific_force_mps2()));
        return open();
      },
      only);
  readers[0] = &subs.add(
      p, dds::specs::kRawGyro,
      [&, open](const GyroSample& g, const SampleInfo& i) {
        route(state, g, i, Input::kGyro, dds::to_eigen(g.angular_rate_radps()));
        return open();
      },
      only);
  auto imu = subs.add_optional(
      p, dds::specs::kRawImu,
      [&, open](const ImuSample& m, const SampleInfo& i) {
        route_imu(state, m, i);
        return open();
      },
      only);
  if (imu)
    readers[kImuReader] = *imu;
  else
    spdlog::warn("{}: not read, accelerometer and gyroscope only from their own topics ({})",
                 dds::topics::kRawImu, imu.error());
  subs.add(
      p, dds::specs::kCalibrationMag,
      [&](const MagCalibration& cal) {
        SensorFusion* s = state.sensors.get(cal.sensor_id().to_string());
        if (s == nullptr) return;
        const double field = cal.field_uT(), dip = cal.dip_deg();
        // NaN means unknown (learned from the samples); anything else must be a field and a dip.
        if (!(std::isnan(field) || (field > 0 && field < 10000)) ||
            !(std::isnan(dip) || std::abs(dip) <= 90)) {
          ++state.bad_calibration;
          spdlog::warn("{}: calibration #{} refused: field {} uT, dip {} deg",
                       cal.sensor_id().to_string(), cal.seq(), field, dip);
          return;
        }
        s->core.set_magnetic_reference(field, dip);
        spdlog::info("{}: calibration #{}: reference field {:.2f} uT, dip {:.1f} deg",
                     cal.sensor_id().to_string(), cal.seq(), field, dip);
      },
      only);
}

// What DDS itself reports, where the QoS profiles ask it to watch deadline and liveliness. Read
// before taking the handlers' lock (no reader call under it: data_callback.hpp).
struct MiddlewareWatch {
  std::uint64_t deadline_missed = 0;
  std::array<bool, kInputReaders> lost{};
  std::array<InstanceHandle_t, kInputReaders> lost_writer{};
};
MiddlewareWatch poll_middleware(const InputReaders& readers) {
  MiddlewareWatch w;
  for (std::size_t i = 0; i < readers.size(); ++i) {
    if (readers[i] == nullptr) continue;  // raw/imu when it could not be read
    eprosima::fastdds::dds::RequestedDeadlineMissedStatus dm;
    eprosima::fastdds::dds::LivelinessChangedStatus lc;
    readers[i]->get_requested_deadline_missed_status(dm);
    w.deadline_missed += static_cast<std::uint64_t>(dm.total_count_change);
    readers[i]->get_liveliness_changed_status(lc);
    w.lost[i] = lc.not_alive_count_change > 0;
    w.lost_writer[i] = lc.last_publication_handle;
  }
  return w;
}

void check_staleness(FusionState& state, const MiddlewareWatch& mw) {
  const auto now = fusion::FusionCore::Clock::now();
  for (std::size_t i = 0; i < mw.lost.size(); ++i) state.liveliness_lost += mw.lost[i] ? 1 : 0;
  state.deadline_missed += mw.deadline_missed;
  state.sensors.for_each([&](const std::string&, SensorFusion& s) {
    // An input is lost when the writer of its newest sample is: on its own topic, or for the
    // accelerometer and gyroscope on ecompass/raw/imu.
    const auto lost_on = [&](std::size_t reader, std::size_t input) {
      return mw.lost[reader] && s.writer_of[input] == mw.lost_writer[reader];
    };
    std::array<bool, 3> lost{};
    for (std::size_t i = 0; i < lost.size(); ++i)
      lost[i] =
          lost_on(i, i) || (i != static_cast<std::size_t>(Input::kMag) && lost_on(kImuReader, i));
    s.core.check_stale(now, lost);
  });
}

// A loop that did not run for longer than stale_after means this process was stopped (SIGSTOP,
// a paused VM), not its inputs: their samples are queued and on their way. Judged stale then,
// the last estimate, from before the stop, was republished and took the heading back from the
// standby with a stamp seconds old; staleness is judged again once stale_after has passed.
class StallGuard {
 public:
  explicit StallGuard(double stale_after_s)
      : stale_after_(std::chrono::duration_cast<std::chrono::steady_clock::duration>(
            std::chrono::duration<double>(stale_after_s))) {}
  bool may_judge_staleness() {
    const auto now = std::chrono::steady_clock::now();
    if (now - last_ > stale_after_) hold_until_ = now + stale_after_;
    last_ = now;
    return now >= hold_until_;
  }

 private:
  std::chrono::steady_clock::duration stale_after_;
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
  std::chrono::steady_clock::time_point hold_until_{};
};

// How often the loop judges staleness and reports status: a tenth of stale_after, so an input is
// judged stale at most 10 % late; every 50 ms at the default 0.5 s. (A fixed 20 ms woke the
// thread 50 times a second: 0.095 % of a core idle, against 0.042 % at 50 ms, from
// /proc/PID/task/TID/schedstat over 20 s; at 100 Hz the fusion takes about 1.8 %.)
std::chrono::microseconds judge_period(double stale_after_s) {
  const double s = std::clamp(stale_after_s / 10.0, 0.001, 0.05);
  return std::chrono::microseconds(static_cast<std::int64_t>(s * 1e6));
}

int run_fusion(FusionConfig& cfg) {
  component::finalize(cfg.common, "fusion");
  auto setup = core_setup(cfg);
  if (!setup) {
    spdlog::error("{}", setup.error());
    return kExitUsage;
  }
  if (auto loaded = load_field_model(*setup); !loaded) {
    spdlog::error("{}", loaded.error());
    return kExitFailure;
  }
  const std::string only = cfg.restricted ? cfg.common.sensor_id : "";

  dds::Subscriptions subs;  // outlives the readers (declared before the participant)
  dds::Participant p(component::participant_config(cfg.common));
  auto wqos = p.writer_qos(dds::specs::kHeading.writer_profile);
  wqos.ownership_strength().value = static_cast<uint32_t>(cfg.strength);
  auto& heading_writer =
      p.create_writer(p.topic<HeadingPubSubType>(dds::specs::kHeading.name), wqos);
  component::StatusReporter status(p, cfg.common.component_id, COMPONENT_FUSION, only);
  const std::string producer = cfg.common.component_id;
  std::uint64_t written = 0;
  std::unique_ptr<ros2::Ros2Publisher> ros;
  if (cfg.ros2.enabled)
    ros = std::make_unique<ros2::Ros2Publisher>(p, ros2::kFusionTopics, cfg.common.sensor_id,
                                                cfg.ros2.frame_id);
  FusionState state{dds::SensorTable<SensorFusion>(
                        only, cfg.max_sensors,
                        [&](const std::string& id) {
                          spdlog::info("sensor '{}': first sample, fusing it", id);
                          return std::make_unique<SensorFusion>(id, *setup, heading_writer,
                                                                producer, written, ros.get());
                        }),
                    &written, ros.get()};
  spdlog::info("fusing {} with {} (ownership strength {}) on domain {}",
               only.empty() ? "every sensor" : "sensor '" + only + "'", cfg.filter, cfg.strength,
               p.config().domain_id);

  component::RunBound bound(cfg.common);
  InputReaders readers{};
  auto binding = subs.bind();
  subscribe(subs, p, state, bound, only, readers);
  StallGuard stall(cfg.stale_after_s);
  const auto period = judge_period(cfg.stale_after_s);
  for (;;) {
    std::this_thread::sleep_for(period);
    const MiddlewareWatch mw = poll_middleware(readers);
    if (ros) ros->make_pending_writers();  // not in the receive thread, not under its lock
    const bool judge = stall.may_judge_staleness();
    std::lock_guard<std::mutex> lock(subs.mutex());
    if (bound.done(state.headings())) break;
    if (judge) check_staleness(state, mw);
    if (!status.due()) continue;
    const auto [health, detail] = describe(state);
    status.report(health, detail, std::numeric_limits<double>::quiet_NaN(), state.counters());
  }
  binding.unbind();  // the receive thread must be free while the writer waits for acknowledgments
  state.sensors.for_each([](const std::string&, SensorFusion& s) { s.core.flush(); });
  heading_writer.wait_for_acknowledgments(eprosima::fastrtps::Duration_t(3, 0));
  if (ros) ros->flush();
  status.report(HEALTH_STOPPED, "stopped", std::numeric_limits<double>::quiet_NaN(),
                state.counters(), true);
  spdlog::info("stopped: {} headings published", state.headings());
  p.set_exit_status(kExitOk);
  return kExitOk;
}

}  // namespace

void add_fusion_command(CLI::App& app, Command& command) {
  auto cfg = std::make_shared<FusionConfig>();
  auto* sub = app.add_subcommand("fusion", "Tilt-compensated, Kalman-filtered heading over DDS");
  component::add_common_options(*sub, cfg->common);
  auto* sensor = sub->get_option("--sensor-id");
  sensor->description("Fuse only this sensor module (default: every module on the domain)");
  sensor->default_str("");  // not given means every module: --print-config shows none
  sub->add_option("--filter", cfg->filter, "kf | ekf | ukf")->capture_default_str();
  sub->add_option("--declination-deg", cfg->declination_deg, "Magnetic declination, east positive")
      ->check(component::finite_in(-180, 180, "deg"));
  component::add_position_option(
      *sub, "--position", cfg->position,
      "LAT LON HEIGHT_M (spaces or commas): declination from the World Magnetic Model", 3);
  // 3 values: the height matters to the declination less than the model's own error, but a
  // fusion on a vehicle is told all three (LAT LON alone is refused, not put at sea level).
  sub->add_option("--strength", cfg->strength,
                  "Ownership strength of ecompass/heading (highest live wins)")
      ->check(component::integer_in(0, 2147483647))
      ->capture_default_str();
  sub->add_option(
         "--align-window", cfg->align_window_s,
         "An input silent this long (wall time) stops holding the others back in time alignment, s")
      ->check(component::finite_in(0.001, 60, "s"))
      ->capture_default_str();
  sub->add_option("--stale-after", cfg->stale_after_s, "An input silent this long is stale, s")
      ->check(component::finite_in(0.001, 3600, "s"))
      ->capture_default_str();
  sub->add_option("--max-sensors", cfg->max_sensors,
                  "Serve at most this many sensor modules (others are counted)")
      ->check(component::integer_in(1, 4096))
      ->capture_default_str();
  add_param_options(*sub, cfg->params);
  ros2::add_ros2_options(*sub, cfg->ros2);
  sub->callback([cfg, sensor, &command] {
    // Whether --sensor-id was given is known once a --config file was applied (after parsing).
    command.run = [cfg, sensor] {
      cfg->restricted = sensor->count() > 0;
      return run_fusion(*cfg);
    };
    command.check = [cfg]() -> Expected<void> {
      if (auto setup = core_setup(*cfg); !setup) return Unexpected(setup.error());
      return {};
    };
  });
}

}  // namespace ecompass::cli
