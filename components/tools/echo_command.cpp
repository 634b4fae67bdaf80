// `ecompass echo TOPIC`: print any ecompass topic as it arrives, as text or CSV. The ROS 2 topics
// of --ros2 too, by their DDS name (rt/ecompass/imu, rt/ecompass/imu1/mag_raw, ...) or their ROS
// name (/ecompass/imu).
#include <spdlog/spdlog.h>

#include <cstdio>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <functional>
#include <map>
#include <type_traits>
#include <utility>

#include "commands.hpp"
#include "ecompass/component/common_options.hpp"
#include "ecompass/dds/participant.hpp"
#include "ecompass/dds/topics.hpp"
#include "ecompassPubSubTypes.h"
#include "geometry_msgs/msg/Vector3StampedPubSubTypes.h"
#include "ros2_format.hpp"
#include "ros2_publisher.hpp"
#include "ros_names.hpp"
#include "sensor_msgs/msg/ImuPubSubTypes.h"
#include "sensor_msgs/msg/MagneticFieldPubSubTypes.h"
#include "topic_format.hpp"

namespace ecompass::cli {

namespace {

struct EchoConfig {
  component::CommonOptions common;
  std::string topic;
  bool csv = false;
  std::string sensor_filter;  // only this sensor_id (empty: all)
};

// Whether T has a sensor_id (our types do; ROS 2 messages do not: a topic per sensor instead).
template <typename T, typename = void>
constexpr bool kKeyed = false;
template <typename T>
constexpr bool kKeyed<T, std::void_t<decltype(std::declval<const T&>().sensor_id())>> = true;

template <typename T, typename PubSub>
int echo(const EchoConfig& cfg, const std::string& reader_profile) {
  dds::Participant participant(component::participant_config(cfg.common));
  auto& topic = participant.topic<PubSub>(cfg.topic);
  auto& reader = participant.create_reader(topic, participant.reader_qos(reader_profile));
  component::RunBound bound(cfg.common);
  if (cfg.csv) std::printf("%s\n", tools::TopicFormat<T>::header().c_str());
  std::fflush(stdout);
  std::uint64_t printed = 0;
  while (!bound.done(printed)) {
    if (!reader.wait_for_unread_message(eprosima::fastrtps::Duration_t(0, 100000000))) continue;
    T sample;
    eprosima::fastdds::dds::SampleInfo info;
    while (reader.take_next_sample(&sample, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      if constexpr (kKeyed<T>) {
        if (!cfg.sensor_filter.empty() && sample.sensor_id().to_string() != cfg.sensor_filter)
          continue;
      }
      const std::string line =
          cfg.csv ? tools::TopicFormat<T>::csv(sample) : tools::TopicFormat<T>::text(sample);
      std::printf("%s\n", line.c_str());
      ++printed;
      if (bound.done(printed)) break;
    }
    std::fflush(stdout);
  }
  std::fflush(stdout);
  participant.set_exit_status(kExitOk);
  return kExitOk;
}

// `cfg.topic` is one of ours (echo_topic).
int echo_ros2(EchoConfig& cfg) {
  const auto kind = tools::ros2_kind(cfg.topic);
  if (!kind) return kExitUsage;
  switch (*kind) {
    case tools::Ros2Kind::kImu:
      return echo<sensor_msgs::msg::Imu, sensor_msgs::msg::ImuPubSubType>(cfg,
                                                                          ros2::kRos2ReaderProfile);
    case tools::Ros2Kind::kMagneticField:
      return echo<sensor_msgs::msg::MagneticField, sensor_msgs::msg::MagneticFieldPubSubType>(
          cfg, ros2::kRos2ReaderProfile);
    case tools::Ros2Kind::kHeading:
      return echo<geometry_msgs::msg::Vector3Stamped, geometry_msgs::msg::Vector3StampedPubSubType>(
          cfg, ros2::kRos2ReaderProfile);
  }
  return kExitUsage;
}

using EchoFn = std::function<int(const EchoConfig&)>;
const std::map<std::string, EchoFn>& echo_topics() {
  static const std::map<std::string, EchoFn> kTopics = {
      {dds::topics::kRawMag,
       [](auto& c) { return echo<MagSample, MagSamplePubSubType>(c, "ecompass.sample.reader"); }},
      {dds::topics::kRawAccel,
       [](auto& c) {
         return echo<AccelSample, AccelSamplePubSubType>(c, "ecompass.sample.reader");
       }},
      {dds::topics::kRawGyro,
       [](auto& c) { return echo<GyroSample, GyroSamplePubSubType>(c, "ecompass.sample.reader"); }},
      {dds::topics::kRawImu,
       [](auto& c) { return echo<ImuSample, ImuSamplePubSubType>(c, "ecompass.sample.reader"); }},
      {dds::topics::kCalibratedMag,
       [](auto& c) {
         return echo<CalibratedMagSample, CalibratedMagSamplePubSubType>(c,
                                                                         "ecompass.sample.reader");
       }},
      {dds::topics::kCalibrationMag,
       [](auto& c) {
         return echo<MagCalibration, MagCalibrationPubSubType>(c, "ecompass.calibration.reader");
       }},
      {dds::topics::kCalibrationCommand,
       [](auto& c) {
         return echo<CalibrationCommand, CalibrationCommandPubSubType>(c,
                                                                       "ecompass.command.reader");
       }},
      {dds::topics::kHeading,
       [](auto& c) { return echo<Heading, HeadingPubSubType>(c, "ecompass.heading.reader"); }},
      {dds::topics::kStatus,
       [](auto& c) {
         return echo<ComponentStatus, ComponentStatusPubSubType>(c, "ecompass.status.reader");
       }},
  };
  return kTopics;
}

// What is wrong with the SENSOR part of rt/ecompass/[SENSOR/]LAST, empty when nothing: our
// writers spell a sensor_id as a ROS name token (ros_names.hpp: "a b" is a_b), so a segment that
// is empty, holds '..' or a blank, or is not a token names no topic we write (echo waited for it
// silently).
std::string ros2_sensor_segment_problem(const std::string& dds_topic) {
  const std::string ns = std::string(ros2::kTopicNamespace) + "/";
  if (dds_topic.rfind(ns, 0) != 0)
    return "our ROS 2 topics are under " + ns.substr(2) + " (rt/ecompass/... on DDS)";
  const std::string rest = dds_topic.substr(ns.size());
  const std::size_t slash = rest.find('/');
  if (slash == std::string::npos) return "";  // the primary sensor's topic
  const std::string sensor = rest.substr(0, slash);
  if (rest.find('/', slash + 1) != std::string::npos || ros2::ros_name_token(sensor) != sensor)
    return "'" + sensor +
           "' is no sensor segment of ours: a sensor_id spelled as a ROS name token (letters, "
           "digits and single underscores, not starting with a digit; 'a b' is a_b)";
  return "";
}

// The topic as the run reads it ("heading" is ecompass/heading, "/ecompass/imu" the ROS 2 topic
// rt/ecompass/imu), or why it is none of ours: checked by --print-config as by the run.
Expected<std::string> echo_topic(const EchoConfig& cfg) {
  std::string name = cfg.topic;
  if (name.rfind("/", 0) == 0) name = "rt" + name;
  if (name.rfind("rt/", 0) == 0) {
    if (!tools::ros2_kind(name))
      return Unexpected("'" + cfg.topic +
                        "' is no ROS 2 topic of ours (rt/ecompass/[SENSOR/]imu, mag, heading, "
                        "imu_raw, mag_raw)");
    if (!cfg.sensor_filter.empty())
      return Unexpected(
          "--sensor-id does not apply to ROS 2 topics (each sensor has its own: "
          "rt/ecompass/SENSOR/...)");
    if (auto sensor = ros2_sensor_segment_problem(name); !sensor.empty())
      return Unexpected("'" + cfg.topic + "': " + sensor);
    return name;
  }
  if (name.rfind("ecompass/", 0) != 0) name = "ecompass/" + name;  // `echo heading` works too
  if (echo_topics().count(name) == 0) {
    std::string known;
    for (const auto& kv : echo_topics()) known += " " + kv.first;
    return Unexpected("unknown topic '" + cfg.topic + "'; known:" + known +
                      " rt/ecompass/{imu,mag,heading,imu_raw,mag_raw} (ROS 2, --ros2)");
  }
  return name;
}

int run_echo(EchoConfig& cfg) {
  component::finalize(cfg.common, "echo");
  const auto name = echo_topic(cfg);
  if (!name) {
    std::fprintf(stderr, "ecompass echo: %s\n", name.error().c_str());
    return kExitUsage;
  }
  cfg.topic = *name;
  if (name->rfind("rt/", 0) == 0) return echo_ros2(cfg);
  return echo_topics().at(*name)(cfg);
}

}  // namespace

void add_echo_command(CLI::App& app, Command& command) {
  auto cfg = std::make_shared<EchoConfig>();
  cfg->common.sensor_id = "";
  auto* sub = app.add_subcommand("echo", "Print an ecompass topic as it arrives (text or CSV)");
  sub->add_option("topic", cfg->topic,
                  "Topic name, e.g. ecompass/heading, heading, or a ROS 2 topic rt/ecompass/imu")
      ->required();
  sub->add_flag("--csv", cfg->csv, "CSV with a header line instead of text");
  component::add_common_options(*sub, cfg->common, /*with_sensor=*/false);
  sub->add_option("--sensor-id", cfg->sensor_filter, "Only samples of this sensor_id");
  sub->callback([cfg, &command] {
    command.run = [cfg] {
      cfg->common.sensor_id = cfg->sensor_filter.empty() ? "any" : cfg->sensor_filter;
      return run_echo(*cfg);
    };
    command.check = [cfg]() -> Expected<void> {
      if (auto name = echo_topic(*cfg); !name) return Unexpected(name.error());
      return {};
    };
  });
}

}  // namespace ecompass::cli
