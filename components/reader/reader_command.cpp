// `ecompass reader`: CAN frames (SocketCAN, a candump log, or the simulator) decoded by a DBC and
// a mapping, published as raw magnetometer, accelerometer and gyroscope samples keyed by
// sensor_id, with the frame's kernel receive timestamp and a sequence number per topic
// (--imu-topic combined: accelerometer and gyroscope of one frame as one ecompass/raw/imu). A bus
// with several modules: the mapping's `modules:` name each module's sensor_id (unnamed ones are
// --sensor-id for the first, "<id>-<n>" for the others).
// --ros2: also ROS 2 raw messages (components/ros2): rt/ecompass/imu_raw (sensor_msgs/Imu per
// accelerometer sample, no orientation, the newest gyro sample beside it) and
// rt/ecompass/mag_raw (sensor_msgs/MagneticField, uncalibrated); samples flagged out of range
// are not sent to ROS.
//
// Status counters (ecompass/status): frames, frames_decoded, samples, unknown_id, dlc_too_short,
// crc_errors, counter_repeated, counter_stale, frames_lost, out_of_range, saturated,
// published_mag/accel/gyro (and published_imu with --imu-topic combined or both), write_failures,
// time_beyond_stamp (samples of frames stamped past what a DDS Stamp holds, 2038-01-19),
// bus_events, and the source's own (can_*, log_*, sim_frames); with --ros2 the ros2_* counters of
// components/ros2/ros2_publisher.hpp; on a live bus also the time rules' drops (time_out_of_range,
// time_not_increasing, time_in_future, time_streams_refused).
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <map>
#include <thread>

#include "commands.hpp"
#include "ecompass.h"
#include "ecompass/component/common_options.hpp"
#include "ecompass/component/option_checks.hpp"
#include "ecompass/component/shutdown.hpp"
#include "ecompass/component/status_reporter.hpp"
#include "ecompass/component/yaml_config.hpp"
#include "ecompass/dds/bounded.hpp"
#include "ecompass/dds/participant.hpp"
#include "ecompass/dds/sensor_table.hpp"
#include "ecompass/dds/time.hpp"
#include "ecompass/dds/topic_spec.hpp"
#include "ecompass/sim/frame_generator.hpp"
#include "ecompass/sim/trajectory.hpp"
#include "ecompass/transport/can_filter.hpp"
#include "ecompass/transport/dbc.hpp"
#include "ecompass/transport/frame_stamp_check.hpp"
#include "ecompass/transport/imu_grouping.hpp"
#include "ecompass/transport/mapping.hpp"
#include "ecompass/transport/sample_decoder.hpp"
#include "ecompassPubSubTypes.h"
#include "frame_source.hpp"
#include "ros2_publisher.hpp"
#include "sim_field.hpp"

namespace ecompass::cli {

namespace {

struct ReaderConfig {
  component::CommonOptions common;
  std::string can;      // --can IFACE
  std::string candump;  // --candump FILE
  bool pace = false;
  double speed = 1.0;
  std::string sim;  // --sim SCENARIO
  double sim_duration = 60.0;
  std::uint64_t seed = 1;
  double sim_start_s = 0.0;          // epoch seconds of t=0 (0: now)
  std::vector<double> sim_position;  // LAT LON [HEIGHT_M]: the simulated field from the WMM there
  sim::SampleRateOptions sim_rates;  // as `ecompass sim`'s
  bool fd = false;
  std::string dbc, mapping, filter;
  bool strict_dbc = false;             // --strict-dbc
  std::string imu_topic = "separate";  // --imu-topic: a name of kImuTopicNames
  double wait_subscribers_s = -1;      // <0: 5 s for a log or the simulator, 0 for a live bus
  ros2::Ros2Options ros2;
};

// Which topics carry the accelerometer and gyroscope (--imu-topic, checked to be one of these
// names).
enum class ImuTopics {
  kSeparate,  // ecompass/raw/accel and ecompass/raw/gyro (the default, as always)
  kCombined,  // ecompass/raw/imu only: one sample per frame's pair (half the samples at 1 kHz)
  kBoth,      // all three, for subscribers of either
};
const std::map<std::string, ImuTopics> kImuTopicNames{{"separate", ImuTopics::kSeparate},
                                                      {"combined", ImuTopics::kCombined},
                                                      {"both", ImuTopics::kBoth}};

// Publishes decoded samples; one writer per topic, one sequence per (topic, sensor).
class RawPublisher {
 public:
  // `names`: the DDS key of every module of the mapping (module_keys).
  // `ros`: also the ROS 2 raw messages (--ros2), or null.
  RawPublisher(dds::Participant& p, const std::string& sensor_prefix, bool simulated,
               std::map<std::uint32_t, std::string> names, ImuTopics imu_topics,
               ros2::Ros2Publisher* ros)
      : sensor_prefix_(sensor_prefix), simulated_(simulated), names_(std::move(names)), ros_(ros) {
    const auto qos = p.writer_qos(dds::specs::kRawMag.writer_profile);
    mag_ = &p.create_writer(p.topic<MagSamplePubSubType>(dds::topics::kRawMag), qos);
    if (imu_topics != ImuTopics::kCombined) {
      accel_ = &p.create_writer(p.topic<AccelSamplePubSubType>(dds::topics::kRawAccel), qos);
      gyro_ = &p.create_writer(p.topic<GyroSamplePubSubType>(dds::topics::kRawGyro), qos);
    }
    if (imu_topics != ImuTopics::kSeparate)
      imu_ = &p.create_writer(p.topic<ImuSamplePubSubType>(dds::topics::kRawImu), qos);
  }

  // The DDS key of a transport sensor number (module_keys: every module the mapping has).
  std::string key(std::uint32_t sensor_number) {
    if (auto it = names_.find(sensor_number); it != names_.end()) return it->second;
    return sensor_prefix_ + "-" + std::to_string(sensor_number);  // not in the mapping: none
  }

  // The samples of one decoded frame.
  void publish_frame(const std::vector<transport::SensorSample>& samples) {
    if (!stamps_fit(samples)) return;
    for (const auto& s : samples) {
      if (s.kind == transport::SensorKind::kMag || accel_ != nullptr)
        write_separate(s, key(s.sensor_id), flags_of(s));
    }
    if (imu_ != nullptr) {
      transport::group_imu_samples(samples, groups_);
      for (const auto& g : groups_) write_imu(g);
    }
    if (ros_ != nullptr) to_ros(samples);
  }

  std::uint64_t beyond_stamp() const { return beyond_stamp_; }
  std::uint64_t total() const {
    return published_[0] + published_[1] + published_[2] + published_[3];
  }
  void add_counters(component::Counters& c) const {
    c.emplace_back("published_mag", published_[0]);
    c.emplace_back("published_accel", published_[1]);
    c.emplace_back("published_gyro", published_[2]);
    if (imu_ != nullptr) c.emplace_back("published_imu", published_[3]);
    c.emplace_back("write_failures", write_failures_);
    c.emplace_back("time_beyond_stamp", beyond_stamp_);
  }
  // Waits until every writer has a matched subscriber (or the timeout): samples written before
  // a VOLATILE reader matched are never delivered to it, which matters for a log replayed as
  // fast as possible. Returns whether all matched.
  bool wait_for_subscribers(std::chrono::duration<double> timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    eprosima::fastdds::dds::PublicationMatchedStatus st;
    for (auto* w : writers()) {
      while (true) {
        w->get_publication_matched_status(st);
        if (st.current_count > 0) break;
        if (std::chrono::steady_clock::now() >= deadline || component::shutdown_requested())
          return false;
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
    }
    return true;
  }

  // Reliable delivery of what was written before the process exits.
  void flush() {
    const eprosima::fastrtps::Duration_t wait(5, 0);
    for (auto* w : writers()) w->wait_for_acknowledgments(wait);
  }

 private:
  enum Topic { kMagTopic, kAccelTopic, kGyroTopic, kImuTopic };

  std::vector<eprosima::fastdds::dds::DataWriter*> writers() const {
    std::vector<eprosima::fastdds::dds::DataWriter*> all;
    for (auto* w : {mag_, accel_, gyro_, imu_})
      if (w != nullptr) all.push_back(w);
    return all;
  }

  // A frame stamped past what the IDL's Stamp holds (dds::kMaxStampNs, 2038-01-19) is dropped
  // whole and counted, not written with a wrapped time: the time rules allow files to 2100, and a
  // candump log or a host clock can carry such a stamp.
  bool stamps_fit(const std::vector<transport::SensorSample>& samples) {
    for (const auto& s : samples) {
      if (dds::fits_stamp(s.stamp_ns)) continue;
      if (beyond_stamp_ == 0)
        spdlog::warn(
            "a frame stamped {} ns is past 2038-01-19T03:14:07Z, the last time a DDS Stamp "
            "(int32 sec, as builtin_interfaces/Time) holds: its samples are dropped (counted "
            "time_beyond_stamp, warned once)",
            s.stamp_ns);
      beyond_stamp_ += samples.size();
      return false;
    }
    return true;
  }

  std::uint32_t flags_of(const transport::SensorSample& s) const {
    std::uint32_t flags = simulated_ ? SAMPLE_FLAG_SIMULATED : 0u;
    if (s.flags & transport::kSampleOutOfRange) flags |= SAMPLE_FLAG_OUT_OF_RANGE;
    if (s.flags & transport::kSampleFramesLost) flags |= SAMPLE_FLAG_COUNTER_GAP;
    if (s.flags & transport::kSampleSaturated) flags |= SAMPLE_FLAG_SATURATED;
    return flags;
  }

  void write_separate(const transport::SensorSample& s, const std::string& id,
                      std::uint32_t flags) {
    switch (s.kind) {
      case transport::SensorKind::kMag: {
        MagSample m;
        fill(m, id, s.stamp_ns, next_seq(kMagTopic, id), flags);
        m.field_uT(dds::to_idl(s.value));
        count(kMagTopic, mag_->write(&m));
        break;
      }
      case transport::SensorKind::kAccel: {
        AccelSample a;
        fill(a, id, s.stamp_ns, next_seq(kAccelTopic, id), flags);
        a.specific_force_mps2(dds::to_idl(s.value));
        count(kAccelTopic, accel_->write(&a));
        break;
      }
      case transport::SensorKind::kGyro: {
        GyroSample g;
        fill(g, id, s.stamp_ns, next_seq(kGyroTopic, id), flags);
        g.angular_rate_radps(dds::to_idl(s.value));
        count(kGyroTopic, gyro_->write(&g));
        break;
      }
    }
  }

  // An absent part is NaN with SAMPLE_FLAG_ABSENT (the IDL's rule for a value not known).
  void write_imu(const transport::ImuGroup& g) {
    const std::string id = key(g.sensor_id);
    const std::uint32_t absent = SAMPLE_FLAG_ABSENT | (simulated_ ? SAMPLE_FLAG_SIMULATED : 0u);
    const Eigen::Vector3d nan = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
    ImuSample m;
    dds::assign_prechecked(m.sensor_id(), id, "sensor_id");
    m.stamp(dds::to_stamp(g.stamp_ns));
    m.seq(next_seq(kImuTopic, id));
    m.specific_force_mps2(dds::to_idl(g.accel != nullptr ? g.accel->value : nan));
    m.accel_flags(g.accel != nullptr ? flags_of(*g.accel) : absent);
    m.angular_rate_radps(dds::to_idl(g.gyro != nullptr ? g.gyro->value : nan));
    m.gyro_flags(g.gyro != nullptr ? flags_of(*g.gyro) : absent);
    count(kImuTopic, imu_->write(&m));
  }

  std::uint64_t next_seq(Topic topic, const std::string& id) { return seqs_[{topic, id}]++; }
  void count(Topic topic, bool written) {
    ++published_[topic];
    if (!written) ++write_failures_;
  }

  // ROS 2 raw messages: an Imu (no orientation) per accelerometer sample with the newest gyro
  // sample beside it, a MagneticField per magnetometer sample (uncalibrated); none of a sample
  // flagged out of range or saturated (ROS 2's messages have no flags to say so). A frame's own
  // gyroscope sample (the FD frame carries one) goes first, so its accelerometer's Imu carries the
  // gyroscope of the same instant, not the frame before's.
  void to_ros(const std::vector<transport::SensorSample>& samples) {
    for (const bool gyro : {true, false}) {
      for (const auto& s : samples) {
        if ((s.kind == transport::SensorKind::kGyro) == gyro &&
            (flags_of(s) & (SAMPLE_FLAG_OUT_OF_RANGE | SAMPLE_FLAG_SATURATED)) == 0)
          to_ros(key(s.sensor_id), s);
      }
    }
  }
  void to_ros(const std::string& id, const transport::SensorSample& s) {
    auto& inputs = ros_inputs_[id];
    switch (s.kind) {
      case transport::SensorKind::kGyro:
        inputs.set_gyro(s.stamp_ns, s.value);
        break;
      case transport::SensorKind::kAccel:
        inputs.set_accel(s.stamp_ns, s.value);
        ros_->publish(id, inputs.imu(s.stamp_ns));
        break;
      case transport::SensorKind::kMag:
        ros_->publish(id, ros2::mag_content(s.stamp_ns, s.value));
        break;
    }
  }

  template <typename T>
  static void fill(T& out, const std::string& id, std::int64_t stamp_ns, std::uint64_t seq,
                   std::uint32_t flags) {
    dds::assign_prechecked(out.sensor_id(), id, "sensor_id");
    out.stamp(dds::to_stamp(stamp_ns));
    out.seq(seq);
    out.flags(flags);
  }

  std::string sensor_prefix_;
  bool simulated_;
  std::map<std::uint32_t, std::string> names_;
  eprosima::fastdds::dds::DataWriter* mag_ = nullptr;
  eprosima::fastdds::dds::DataWriter* accel_ = nullptr;  // null with --imu-topic combined
  eprosima::fastdds::dds::DataWriter* gyro_ = nullptr;   // likewise
  eprosima::fastdds::dds::DataWriter* imu_ = nullptr;    // null with --imu-topic separate
  std::map<std::pair<int, std::string>, std::uint64_t> seqs_;
  std::array<std::uint64_t, 4> published_{};
  std::uint64_t write_failures_ = 0;
  std::uint64_t beyond_stamp_ = 0;  // samples of frames dropped by stamps_fit
  std::vector<transport::ImuGroup> groups_;
  ros2::Ros2Publisher* ros_;
  std::map<std::string, ros2::ImuInputs> ros_inputs_;
};

// Time rules 1, 3 and 4 on a live bus (a candump log has rule 3 in its reader and no rule 4; the
// simulator makes its own stamps). Checked on the frames of ids the mapping decodes: frames of
// foreign ids are counted unknown_id by the decoder anyway, and cannot grow the check's table.
class LiveStampGate {
 public:
  explicit LiveStampGate(bool live) : live_(live) {}
  // One wall-clock reading per batch of frames read together.
  void start_batch() { now_ns_ = live_ ? dds::wall_clock_ns() : 0; }
  bool pass(const transport::SampleDecoder& decoder, const transport::CanFrame& f) {
    if (!live_ || !decoder.maps(f)) return true;
    bool first = false;
    const auto verdict = check_.check(f, now_ns_, &first);
    if (verdict == transport::StampVerdict::kAccepted) return true;
    if (first)
      spdlog::warn(
          "CAN id 0x{:X} stamped {} ns with the host clock at {} ns: frame dropped ({}; "
          "counted, warned once)",
          f.id, f.stamp_ns, now_ns_, transport::to_string(verdict));
    return false;
  }
  std::uint64_t not_increasing() const { return check_.rejections().time_not_increasing; }
  void add_counters(component::Counters& c) const {
    if (!live_) return;
    const auto& r = check_.rejections();
    c.emplace_back("time_out_of_range", r.time_out_of_range);
    c.emplace_back("time_not_increasing", r.time_not_increasing);
    c.emplace_back("time_in_future", r.time_in_future);
    c.emplace_back("time_streams_refused", r.streams_refused);
  }

 private:
  bool live_;
  std::int64_t now_ns_ = 0;
  transport::FrameStampCheck check_;
};

void add_decoder_counters(const transport::DecoderCounters& d, component::Counters& c) {
  c.emplace_back("frames", d.frames);
  c.emplace_back("frames_decoded", d.frames_decoded);
  c.emplace_back("samples", d.samples);
  c.emplace_back("unknown_id", d.unknown_id);
  c.emplace_back("non_data", d.non_data);
  c.emplace_back("dlc_too_short", d.dlc_too_short);
  c.emplace_back("crc_errors", d.crc_errors);
  c.emplace_back("counter_repeated", d.counter_repeated);
  c.emplace_back("counter_stale", d.counter_stale);
  c.emplace_back("frames_lost", d.frames_lost);
  c.emplace_back("out_of_range", d.out_of_range);
  c.emplace_back("saturated", d.saturated);
  c.emplace_back("non_finite", d.non_finite);
  c.emplace_back("frames_non_finite", d.frames_non_finite);
}

// The DDS key of each module of the mapping: its `name:`; else --sensor-id for the first
// unnamed module and "<id>-<n>" (n its sensor number) for the others. Refused: a key the
// calibrator would refuse (it names the module's state file), and two modules under one key
// (an unnamed module's --sensor-id equal to another's name merged two sensors into one stream).
Expected<std::map<std::uint32_t, std::string>> module_keys(const transport::Mapping& mapping,
                                                           const std::string& sensor_id,
                                                           const std::string& source) {
  std::map<std::uint32_t, std::string> keys;
  std::map<std::string, std::size_t> owner;  // key -> index in mapping.modules
  bool first_unnamed = true;
  for (std::size_t i = 0; i < mapping.modules.size(); ++i) {
    const auto& m = mapping.modules[i];
    std::string key = m.name;
    const char* from = "its name";
    if (key.empty()) {
      key = first_unnamed ? sensor_id : sensor_id + "-" + std::to_string(m.sensor_id);
      from = first_unnamed ? "--sensor-id, as the first unnamed module" : "--sensor-id-<n>";
      first_unnamed = false;
    }
    const std::string which = fmt::format("{}: modules[{}] (sensor_id {})", source, i, m.sensor_id);
    if (!dds::file_safe_sensor_id(key))
      return Unexpected(fmt::format(
          "{} would publish as '{}' ({}): a sensor_id must be {} (the calibrator names a file "
          "after it)",
          which, key, from, dds::kFileSafeSensorIdRule));
    if (const auto [it, fresh] = owner.emplace(key, i); !fresh)
      return Unexpected(fmt::format(
          "{} would publish as '{}' ({}), as modules[{}] does: two sensors in one stream; name "
          "the modules apart",
          which, key, from, it->second));
    keys[m.sensor_id] = key;
  }
  return keys;
}

// The DBC, the mapping and the decoder made of them, or what makes one unusable.
// `names`: the DDS key of each module the mapping names.
transport::SampleDecoderCreateResult load_decoder(ReaderConfig& cfg,
                                                  std::map<std::uint32_t, std::string>& names) {
  if (cfg.dbc.empty()) cfg.dbc = sim::reference_dbc_path(cfg.fd);
  if (cfg.mapping.empty()) cfg.mapping = sim::reference_mapping_path(cfg.fd);
  auto dbc = transport::load_dbc(cfg.dbc, transport::DbcParseOptions{cfg.strict_dbc});
  if (!dbc) return Unexpected(dbc.error());
  for (const auto& w : dbc->skipped_warnings()) spdlog::warn("{}", w);
  auto mapping = transport::load_mapping(cfg.mapping);
  if (!mapping) return Unexpected(mapping.error());
  auto keys = module_keys(*mapping, cfg.common.sensor_id, cfg.mapping);
  if (!keys) return Unexpected(keys.error());
  names = std::move(*keys);
  auto created = transport::SampleDecoder::create(*dbc, *mapping);
  if (!created) return Unexpected(cfg.mapping + " with " + cfg.dbc + ": " + created.error());
  return created;
}

// Sped up (--speed above 1, or 0: as fast as it can), the simulator's stamps run ahead of this
// host's clock, and the calibrator and fusion refuse a sample stamped more than 60 s ahead
// (FrameStampCheckParams::max_future_ns, time rule 4): the pipeline stopped after a minute with
// no word from the reader. A warning at start says when that will happen (a bounded test run
// may well stop before).
void warn_if_sim_runs_ahead(const ReaderConfig& cfg, std::int64_t start_ns) {
  const double speed = cfg.speed;
  double wall_s = speed > 0.0 ? cfg.sim_duration / speed : 0.0;  // as fast as it can: none
  if (cfg.common.duration_s > 0.0) wall_s = std::min(wall_s, cfg.common.duration_s);
  const double sim_s = speed > 0.0 ? std::min(cfg.sim_duration, wall_s * speed) : cfg.sim_duration;
  const double offset_s = static_cast<double>(start_ns - dds::wall_clock_ns()) * 1e-9;
  const double limit_s =
      static_cast<double>(transport::FrameStampCheckParams{}.max_future_ns) * 1e-9;
  if (offset_s + sim_s - wall_s <= limit_s) return;
  const std::string when =
      speed > 1.0
          ? fmt::format("after {:.0f} s", std::max(0.0, (limit_s - offset_s) / (speed - 1.0)))
          : "within seconds";
  spdlog::warn(
      "--speed {} with --sim-duration {} s stamps samples ahead of this host's clock: {} they are "
      "more than {:.0f} s ahead, and the calibrator and fusion refuse them (time_in_future); "
      "shorten --sim-duration or --duration, or lower --speed",
      speed, cfg.sim_duration, when, limit_s);
}

// The simulator's options from the reader's --sim* options, or the usage error in them.
Expected<reader::SimSourceOptions> sim_source_options(const ReaderConfig& cfg) {
  reader::SimSourceOptions so;
  auto scenario = sim::parse_scenario(cfg.sim);
  if (!scenario) {
    std::string names;
    for (const auto& n : sim::scenario_names()) names += " " + n;
    return Unexpected("--sim: unknown scenario '" + cfg.sim + "'; known:" + names);
  }
  so.params.trajectory.scenario = *scenario;
  so.params.trajectory.duration_s = cfg.sim_duration;
  so.params.seed = cfg.seed;
  so.params.start_ns =
      cfg.sim_start_s > 0 ? static_cast<std::int64_t>(cfg.sim_start_s * 1e9) : dds::wall_clock_ns();
  // --sim-duration is at most a week, so the sum cannot overflow.
  if (!dds::fits_stamp(so.params.start_ns + static_cast<std::int64_t>(cfg.sim_duration * 1e9)))
    return Unexpected(
        "--sim-start + --sim-duration: the run would end past 2038-01-19T03:14:07Z, the last "
        "time a DDS Stamp (int32 sec) holds");
  if (!cfg.sim_position.empty()) {
    const auto field = cli::field_at(cfg.sim_position, "--sim-position", so.params.start_ns);
    if (!field) return Unexpected(field.error());
    so.params.field = *field;
  }
  sim::set_sample_rates(so.params, cfg.sim_rates, cfg.fd);
  so.fd = cfg.fd;
  so.speed = cfg.speed;
  so.dbc = cfg.dbc;  // the frames are encoded by the description the reader decodes them with
  so.mapping = cfg.mapping;
  return so;
}

// The one frame source the options name (the simulator's options checked beforehand).
// A log's broken time fails the replay for the streams the decoder maps only.
reader::OpenedSource open_source(const ReaderConfig& cfg, const reader::SimSourceOptions& sim,
                                 const transport::SampleDecoder& decoder) {
  if (!cfg.can.empty()) return reader::open_can_source({cfg.can, cfg.filter, true});
  if (!cfg.candump.empty())
    return reader::open_candump_source(
        {cfg.candump, cfg.pace, cfg.speed,
         [&decoder](const std::string&, const transport::CanFrame& f) { return decoder.maps(f); }});
  return reader::open_sim_source(sim);
}

// Health and detail from the source's last status, the bus state and the decoder's rejections.
std::pair<Health, std::string> reader_health(reader::SourceStatus st, transport::BusState bs,
                                             const transport::SampleDecoder& decoder,
                                             const reader::FrameSource& source) {
  if (st == reader::SourceStatus::kInterfaceDown || bs == transport::BusState::kBusOff ||
      bs == transport::BusState::kInterfaceDown) {
    return {HEALTH_ERROR, std::string("bus ") + transport::to_string(bs)};
  }
  if (bs == transport::BusState::kErrorPassive || bs == transport::BusState::kErrorWarning ||
      decoder.counters().rejected() > 0) {
    return {HEALTH_WARNING, std::string("bus ") + transport::to_string(bs) + ", rejected frames " +
                                std::to_string(decoder.counters().rejected())};
  }
  return {HEALTH_OK, std::string("reading ") + source.describe()};
}

// One batch at a time from the source to the raw topics: bus events tracked and logged, frames
// past the live stamp rules decoded, their samples published; and the counters of all of it.
class FramePump {
 public:
  FramePump(transport::SampleDecoder& decoder, reader::FrameSource& source, RawPublisher& publisher,
            ros2::Ros2Publisher* ros, bool live)
      : decoder_(decoder), source_(source), publisher_(publisher), ros_(ros), stamps_(live) {}

  // Waits up to 100 ms for the next batch.
  reader::SourceResult pump() {
    frames_.clear();
    events_.clear();
    auto st = source_.next(frames_, events_, std::chrono::milliseconds(100));
    for (const auto& e : events_) {
      ++bus_events_;
      if (bus_.apply(e))
        spdlog::warn("CAN bus: {} -> {}", transport::to_string(e.kind),
                     transport::to_string(bus_.state()));
    }
    stamps_.start_batch();
    for (std::size_t i = 0; i < frames_.size(); ++i) {
      const auto& f = frames_[i];
      if (!stamps_.pass(decoder_, f)) continue;
      samples_.clear();
      if (const auto verdict = decoder_.decode(f, samples_); transport::refused(verdict))
        source_.refused(i);
      publisher_.publish_frame(samples_);
    }
    if (ros_) ros_->make_pending_writers();
    return st;
  }

  std::pair<Health, std::string> health(reader::SourceStatus st) const {
    return reader_health(st, bus_.state(), decoder_, source_);
  }

  // Frames dropped as not in time order, by the live stamp rules or by the source's own clock.
  std::uint64_t out_of_order() const {
    return stamps_.not_increasing() + source_.records_out_of_order();
  }

  component::Counters counters() const {
    component::Counters c;
    add_decoder_counters(decoder_.counters(), c);
    stamps_.add_counters(c);
    publisher_.add_counters(c);
    c.emplace_back("bus_events", bus_events_);
    source_.add_counters(c);
    if (ros_) ros_->add_counters(c);
    return c;
  }

 private:
  transport::SampleDecoder& decoder_;
  reader::FrameSource& source_;
  RawPublisher& publisher_;
  ros2::Ros2Publisher* ros_;
  transport::BusStateTracker bus_;
  std::uint64_t bus_events_ = 0;
  LiveStampGate stamps_;
  std::vector<transport::CanFrame> frames_;
  std::vector<transport::BusEvent> events_;
  std::vector<transport::SensorSample> samples_;
};

// A log that could not be read to its end (e.g. a line beyond the bound) is a failed replay, not
// a finished one, and so is a log whose frames the topics cannot carry (stamped past 2038); a
// live bus's transient errors and stamps are counted and reported instead.
int replay_status(const ReaderConfig& cfg, const std::string& first_error,
                  std::uint64_t beyond_stamp, const transport::DecoderCounters& d,
                  std::uint64_t published, bool ended) {
  if (cfg.candump.empty()) return kExitOk;
  // A whole log read without one sample published is a wrong log or description, not a replay
  // (it ended with exit 0 and "0 samples published"; `decode` refuses the same log).
  if (ended && d.frames > 0 && published == 0) {
    spdlog::error(
        "{}: replay failed: no sensor sample decoded from {} frames ({} of unknown id, {} "
        "refused: {} CRC errors, {} too short, {} counter errors); check --dbc and --mapping{}",
        cfg.candump, d.frames, d.unknown_id, d.rejected(), d.crc_errors, d.dlc_too_short,
        d.counter_repeated + d.counter_stale, cfg.fd ? "" : " (a log of CAN FD frames needs --fd)");
    return kExitFailure;
  }
  if (!first_error.empty()) {
    spdlog::error("{}: replay failed: {}", cfg.candump, first_error);
    return kExitFailure;
  }
  if (beyond_stamp > 0) {
    spdlog::error("{}: replay failed: {} samples stamped past 2038-01-19T03:14:07Z were dropped",
                  cfg.candump, beyond_stamp);
    return kExitFailure;
  }
  return kExitOk;
}

// The option combinations the reader refuses (usage errors), before anything is opened. No
// source at all is refused by the run only: --print-config of it is a template to complete.
Expected<void> reader_usage(const ReaderConfig& cfg) {
  const int sources = !cfg.can.empty() + !cfg.candump.empty() + !cfg.sim.empty();
  if (sources > 1)
    return Unexpected("give one source: --can IFACE, --candump FILE or --sim SCENARIO");
  // --speed would be accepted and do nothing: a live bus comes at its own pace, an unpaced log
  // as fast as it can be published.
  if (cfg.speed != 1.0 && (!cfg.can.empty() || (!cfg.candump.empty() && !cfg.pace)))
    return Unexpected("--speed paces --sim or --candump with --pace");
  // 0 is the simulator's "as fast as it can"; a paced log at that speed is an unpaced one, which
  // the user should ask for as such (it used to replay at 1x without a word).
  if (!cfg.candump.empty() && cfg.pace && !(cfg.speed > 0.0))
    return Unexpected(
        "--pace needs --speed > 0; to replay the log as fast as it can, leave out "
        "--pace");
  return {};
}

// reader_usage, and the simulator's scenario, time span and position (which the run computes
// once, as it opens the simulator): what --print-config refuses as the run would.
Expected<void> reader_check(const ReaderConfig& cfg) {
  if (auto usage = reader_usage(cfg); !usage) return usage;
  if (cfg.sim.empty()) return {};
  if (const auto sim = sim_source_options(cfg); !sim) return Unexpected(sim.error());
  return {};
}

int run_reader(ReaderConfig& cfg) {
  component::finalize(cfg.common, "reader");
  if (cfg.can.empty() && cfg.candump.empty() && cfg.sim.empty()) {
    spdlog::error("give a source: --can IFACE, --candump FILE or --sim SCENARIO");
    return kExitUsage;
  }
  if (const auto usage = reader_usage(cfg); !usage) {
    spdlog::error("{}", usage.error());
    return kExitUsage;
  }
  std::map<std::uint32_t, std::string> names;
  auto decoder = load_decoder(cfg, names);
  if (!decoder) {
    spdlog::error("{}", decoder.error());
    return kExitFailure;
  }
  reader::SimSourceOptions sim;
  if (!cfg.sim.empty()) {
    auto options = sim_source_options(cfg);
    if (!options) {
      spdlog::error("{}", options.error());
      return kExitUsage;
    }
    sim = std::move(*options);
    warn_if_sim_runs_ahead(cfg, sim.params.start_ns);
  }
  auto opened = open_source(cfg, sim, *decoder);
  if (!opened) {
    spdlog::error("cannot open the frame source: {}", opened.error());
    return kExitFailure;
  }
  auto source = std::move(*opened);

  dds::Participant participant(component::participant_config(cfg.common));
  std::unique_ptr<ros2::Ros2Publisher> ros;
  if (cfg.ros2.enabled)
    ros = std::make_unique<ros2::Ros2Publisher>(participant, ros2::kReaderTopics,
                                                cfg.common.sensor_id, cfg.ros2.frame_id);
  RawPublisher publisher(participant, cfg.common.sensor_id, source->simulated(), names,
                         kImuTopicNames.at(cfg.imu_topic), ros.get());
  component::StatusReporter status(participant, cfg.common.component_id, COMPONENT_READER,
                                   cfg.common.sensor_id);
  // Every module's key, as published (a two-module mapping used to be announced as the one
  // --sensor-id, which its named modules do not use).
  std::string keys;
  for (const auto& [number, key] : names) keys += (keys.empty() ? "'" : ", '") + key + "'";
  if (keys.empty()) keys = "'" + cfg.common.sensor_id + "'";
  spdlog::info("reading {} with {} + {}; publishing sensor{} {} on domain {}", source->describe(),
               cfg.dbc, cfg.mapping, names.size() > 1 ? "s" : "", keys,
               participant.config().domain_id);

  const double wait_s =
      cfg.wait_subscribers_s >= 0 ? cfg.wait_subscribers_s : (cfg.can.empty() ? 5.0 : 0.0);
  // --duration counts from here and bounds the wait too (a wait of an hour ran past it).
  component::RunBound bound(cfg.common);
  const double bounded_wait_s =
      cfg.common.duration_s > 0.0 ? std::min(wait_s, cfg.common.duration_s) : wait_s;
  const auto wait_start = std::chrono::steady_clock::now();
  if (bounded_wait_s > 0 &&
      !publisher.wait_for_subscribers(std::chrono::duration<double>(bounded_wait_s))) {
    const double waited =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - wait_start).count();
    if (component::shutdown_requested())
      spdlog::info("stopped while waiting for subscribers ({:.1f} s)", waited);
    else
      spdlog::warn("not every raw topic has a subscriber after {:.1f} s; starting anyway", waited);
  }

  FramePump frames(*decoder, *source, publisher, ros.get(), !cfg.can.empty());
  std::string first_error;
  bool ended = false;
  while (!bound.done(publisher.total())) {
    const auto st = frames.pump();
    if ((ended = st.status == reader::SourceStatus::kEnd)) break;
    if (st.status == reader::SourceStatus::kError) {
      spdlog::warn("source: {}", st.error);
      if (first_error.empty()) first_error = st.error;
    }
    if (!status.due()) continue;
    const auto [health, detail] = frames.health(st.status);
    status.report(health, detail, std::numeric_limits<double>::quiet_NaN(), frames.counters());
  }
  publisher.flush();
  if (ros) ros->flush();
  const auto d = decoder->counters();
  // A log's records dropped by the time rule never reach the decoder's frame count: said here,
  // or a log of 2501 lines ended as "2007 frames" with no word of the rest.
  const std::uint64_t out_of_order = frames.out_of_order();
  spdlog::info("{}: {} frames, {} samples published, {} rejected, {} unknown ids{}",
               ended ? "end of input" : "stopped", d.frames, publisher.total(), d.rejected(),
               d.unknown_id,
               out_of_order > 0 ? fmt::format(", {} records dropped as not in time order "
                                              "(time_not_increasing)",
                                              out_of_order)
                                : std::string());
  status.report(HEALTH_STOPPED, ended ? "end of input" : "stopped",
                std::numeric_limits<double>::quiet_NaN(), frames.counters(), true);
  const int exit_status =
      replay_status(cfg, first_error, publisher.beyond_stamp(), d, publisher.total(), ended);
  participant.set_exit_status(exit_status);
  return exit_status;
}

}  // namespace

void add_reader_command(CLI::App& app, Command& command) {
  auto cfg = std::make_shared<ReaderConfig>();
  auto* sub = app.add_subcommand("reader", "Publish CAN sensor frames as DDS raw samples");
  component::add_common_options(*sub, cfg->common);
  auto* can = sub->add_option("--can", cfg->can, "SocketCAN interface to read (e.g. can0)");
  // Kernel filters exist on a live socket only: with a log or the simulator they would be
  // accepted and do nothing.
  // Their syntax is checked as the options are read, so a bad one is a usage error (exit 2, and
  // --print-config refuses it), not found only once the participant is up (exit 1).
  sub->add_option("--filter", cfg->filter,
                  "Kernel CAN filters on the --can socket, candump syntax (id:mask,id~mask)")
      ->needs(can)
      ->check(CLI::Validator(
          [](const std::string& text) {
            const auto parsed = transport::parse_can_filters(text);
            return parsed ? std::string() : parsed.error();
          },
          "FILTERS"));
  auto* candump = component::path_option(
      sub->add_option("--candump", cfg->candump, "Replay a candump log instead of a live bus"));
  sub->add_flag("--pace", cfg->pace, "Replay the --candump log paced by its timestamps")
      ->needs(candump);
  sub->add_option("--speed", cfg->speed,
                  "Pace factor for --pace and --sim (0 with --sim: as fast as possible)")
      ->check(component::finite_in(0, 1000))
      ->capture_default_str();
  auto* sim = sub->add_option("--sim", cfg->sim, "Run the simulator in-process with this scenario");
  component::alternative_options({can, candump, sim}, "Source");
  sub->add_option("--sim-duration", cfg->sim_duration, "Simulated motion length, s")
      ->check(component::finite_in(0.001, 604800, "s"))
      ->capture_default_str();
  sub->add_option("--seed", cfg->seed, "Simulator seed")
      ->capture_default_str()
      ->check(component::unsigned_64());
  sub->add_option("--sim-start", cfg->sim_start_s, "Simulator t=0 as epoch seconds (default: now)")
      ->check(component::finite_in(0, 4102444800.0 - 604800.0, "s since the epoch"));
  component::add_position_option(
      *sub, "--sim-position", cfg->sim_position,
      "LAT LON [HEIGHT_M] (spaces or commas): simulate the World Magnetic Model's field there "
      "(default: 50 uT, dip 60 deg, declination 0)",
      2);
  sub->add_option("--mag-rate", cfg->sim_rates.mag_hz,
                  "Simulated magnetometer rate, Hz (default 100; with --fd: the accelerometer's)")
      ->check(component::finite_in(1, 10000, "Hz"));
  sub->add_option("--accel-rate", cfg->sim_rates.accel_hz,
                  "Simulated accelerometer rate, Hz (default 200)")
      ->check(component::finite_in(1, 10000, "Hz"));
  sub->add_option("--gyro-rate", cfg->sim_rates.gyro_hz,
                  "Simulated gyroscope rate, Hz (default: the accelerometer's)")
      ->check(component::finite_in(1, 10000, "Hz"));
  sub->add_option("--wait-subscribers", cfg->wait_subscribers_s,
                  "Seconds to wait for subscribers before replaying (default 5 for "
                  "--candump/--sim, 0 for --can)")
      ->check(component::finite_in(0, 3600, "s"));
  sub->add_flag("--fd", cfg->fd, "Use the CAN FD variant of the reference module");
  component::path_option(sub->add_option("--dbc", cfg->dbc,
                                         "DBC file (default: the reference module's, in "
                                         "share/ecompass/can beside the binary or deploy/can)"));
  component::path_option(sub->add_option("--mapping", cfg->mapping,
                                         "Signal mapping YAML (default: the reference module)"));
  sub->add_flag("--strict-dbc", cfg->strict_dbc,
                "Refuse a DBC with any malformed statement (default: skip those the mapping does "
                "not use, with a warning)");
  sub->add_option("--imu-topic", cfg->imu_topic,
                  "Where accelerometer and gyroscope samples go: separate (ecompass/raw/accel and "
                  "raw/gyro), combined (ecompass/raw/imu: one sample per frame's pair, half the "
                  "samples with CAN FD frames) or both")
      ->check(CLI::IsMember(kImuTopicNames))
      ->capture_default_str();
  ros2::add_ros2_options(*sub, cfg->ros2);
  sub->callback([cfg, &command] {
    command.run = [cfg] { return run_reader(*cfg); };
    command.check = [cfg] { return reader_check(*cfg); };
  });
}

}  // namespace ecompass::cli
