// `ecompass status`: the components on the domain and their health, from the durable
// ecompass/status topic (each component's newest status arrives at once), plus liveliness: a
// component whose status writer loses liveliness while we listen (killed, hung, cut off; lease
// 2 s in deploy/profiles) is shown as LOST, one whose last status is older than three report
// periods as SILENT. Then the ROS 2 topics of --ros2 (rt/ecompass/{imu,mag,heading,imu_raw,
// mag_raw}, the primary sensor's) heard while listening: messages, rate, frame_id and the age of
// the newest header stamp.
#include <algorithm>
#include <cstdio>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <functional>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include "commands.hpp"
#include "ecompass/component/common_options.hpp"
#include "ecompass/component/option_checks.hpp"
#include "ecompass/dds/participant.hpp"
#include "ecompass/dds/time.hpp"
#include "ecompass/dds/topics.hpp"
#include "ecompassPubSubTypes.h"
#include "geometry_msgs/msg/Vector3StampedPubSubTypes.h"
#include "ros2_format.hpp"
#include "ros2_publisher.hpp"
#include "sensor_msgs/msg/ImuPubSubTypes.h"
#include "sensor_msgs/msg/MagneticFieldPubSubTypes.h"
#include "topic_format.hpp"

namespace ecompass::cli {

namespace {

// Writers whose liveliness lapsed while we listened (each change is reported once, so a
// listener sees every one; polling the status would only keep the last).
class LivelinessWatch : public eprosima::fastdds::dds::DataReaderListener {
 public:
  void on_liveliness_changed(eprosima::fastdds::dds::DataReader* /*reader*/,
                             const eprosima::fastdds::dds::LivelinessChangedStatus& s) override {
    std::lock_guard<std::mutex> lock(mutex_);
    // not_alive +1: the lease lapsed; alive -1 with no not_alive change: the writer is gone
    // (its participant left, or its lease ran out at the discovery level).
    if (s.not_alive_count_change > 0 ||
        (s.alive_count_change < 0 && s.not_alive_count_change == 0)) {
      lost_.insert(s.last_publication_handle);
    }
    if (s.alive_count_change > 0) lost_.erase(s.last_publication_handle);
  }
  bool lost(const eprosima::fastrtps::rtps::InstanceHandle_t& writer) {
    std::lock_guard<std::mutex> lock(mutex_);
    return lost_.count(writer) != 0;
  }

 private:
  std::mutex mutex_;
  std::set<eprosima::fastrtps::rtps::InstanceHandle_t> lost_;
};

constexpr double kSilentAfterS = 3.0;  // three status periods (StatusReporter: 1 s)

// One ROS 2 topic heard while listening.
struct Ros2Watch {
  std::string topic;
  tools::Ros2Kind kind = tools::Ros2Kind::kImu;
  std::function<void(Ros2Watch&)> drain;  // takes what arrived, updating the fields below
  std::uint64_t messages = 0;
  std::string frame_id;
  std::int64_t newest_stamp_ns = 0;
  // When the first and the newest message were received (their reception timestamps, not when
  // a batch was taken): the rate is measured between them, not over the whole --wait (which
  // includes discovery, and a topic that started late).
  double first_received_s = 0, last_received_s = 0;
  double rate_hz() const {
    const double span = last_received_s - first_received_s;
    return messages > 1 && span > 0 ? static_cast<double>(messages - 1) / span : 0.0;
  }
};

template <typename Msg, typename PubSub>
Ros2Watch ros2_watch(dds::Participant& p, const std::string& topic, tools::Ros2Kind kind) {
  auto* reader = &p.create_reader(p.topic<PubSub>(topic), p.reader_qos(ros2::kRos2ReaderProfile));
  Ros2Watch watch;
  watch.topic = topic;
  watch.kind = kind;
  watch.drain = [reader](Ros2Watch& w) {
    Msg m;
    eprosima::fastdds::dds::SampleInfo info;
    while (reader->take_next_sample(&m, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      w.last_received_s = info.reception_timestamp.to_ns() * 1e-9;
      if (w.messages++ == 0) w.first_received_s = w.last_received_s;
      w.frame_id = m.header().frame_id();
      w.newest_stamp_ns = static_cast<std::int64_t>(m.header().stamp().sec()) * 1000000000 +
                          m.header().stamp().nanosec();
    }
  };
  return watch;
}

std::vector<Ros2Watch> ros2_watches(dds::Participant& p) {
  using tools::Ros2Kind;
  const std::string ns = "rt/ecompass/";
  std::vector<Ros2Watch> w;
  for (const char* name : {"imu", "imu_raw"})
    w.push_back(ros2_watch<sensor_msgs::msg::Imu, sensor_msgs::msg::ImuPubSubType>(p, ns + name,
                                                                                   Ros2Kind::kImu));
  for (const char* name : {"mag", "mag_raw"})
    w.push_back(
        ros2_watch<sensor_msgs::msg::MagneticField, sensor_msgs::msg::MagneticFieldPubSubType>(
            p, ns + name, Ros2Kind::kMagneticField));
  w.push_back(
      ros2_watch<geometry_msgs::msg::Vector3Stamped, geometry_msgs::msg::Vector3StampedPubSubType>(
          p, ns + "heading", Ros2Kind::kHeading));
  return w;
}

// The ROS 2 block; false when no ROS 2 topic had a message.
bool print_ros2(const std::vector<Ros2Watch>& watches, double now_s) {
  bool header = false;
  for (const auto& w : watches) {
    if (w.messages == 0) continue;
    if (!header)
      std::printf("\n%-28s %-33s %8s %9s %-16s %s\n", "ROS 2 TOPIC", "TYPE", "MESSAGES", "RATE",
                  "FRAME_ID", "STAMP AGE");
    header = true;
    std::printf("%-28s %-33s %8llu %6.1f Hz %-16s %6.1fs\n", w.topic.c_str(),
                tools::ros2_type_name(w.kind), static_cast<unsigned long long>(w.messages),
                w.rate_hz(), w.frame_id.c_str(),
                now_s - static_cast<double>(w.newest_stamp_ns) * 1e-9);
  }
  return header;
}

struct StatusConfig {
  component::CommonOptions common;
  double wait_s = 3.0;
};

int run_status(StatusConfig& cfg) {
  component::finalize(cfg.common, "status");
  dds::Participant participant(component::participant_config(cfg.common));
  auto& topic = participant.topic<ComponentStatusPubSubType>(dds::topics::kStatus);
  LivelinessWatch liveliness;
  auto& reader = participant.create_reader(
      topic, participant.reader_qos("ecompass.status.reader"), &liveliness,
      eprosima::fastdds::dds::StatusMask::liveliness_changed());
  struct Entry {
    ComponentStatus status;
    eprosima::fastrtps::rtps::InstanceHandle_t writer;
    // Every writer heard for this id, with its newest status stamp: two live ones are two
    // processes given one --id, which would otherwise show as one row flapping between them.
    std::map<eprosima::fastrtps::rtps::InstanceHandle_t, std::int64_t> writers;
  };
  std::map<std::string, Entry> components;
  std::vector<Ros2Watch> ros2 = ros2_watches(participant);
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(static_cast<int>(cfg.wait_s * 1000));
  while (std::chrono::steady_clock::now() < deadline) {
    reader.wait_for_unread_message(eprosima::fastrtps::Duration_t(0, 100000000));
    ComponentStatus s;
    eprosima::fastdds::dds::SampleInfo info;
    while (reader.take_next_sample(&s, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      Entry& e = components[s.component_id().to_string()];
      e.status = s;
      e.writer = info.publication_handle;
      e.writers[info.publication_handle] = dds::to_ns(s.stamp());
    }
    for (auto& w : ros2) w.drain(w);
  }
  const double now_s = dds::wall_clock_ns() * 1e-9;
  if (components.empty()) {
    std::printf("no ecompass components found on domain %d within %.1f s\n",
                participant.config().domain_id, cfg.wait_s);
    return print_ros2(ros2, now_s) ? kExitOk : kExitFailure;
  }
  std::printf("%-40s %-8s %-6s %-8s %s\n", "COMPONENT", "HEALTH", "LIVE", "AGE",
              "DETAIL / COUNTERS");
  for (const auto& [id, e] : components) {
    const double age = now_s - dds::to_ns(e.status.stamp()) * 1e-9;
    std::string counters;
    for (const auto& c : e.status.counters()) {
      counters += " " + c.name().to_string() + "=" + std::to_string(c.value());
    }
    // Components report once a second; three missed reports mean it stopped, whatever DDS
    // says (Fast DDS 2.9 was seen not to flag a killed writer's liveliness while other writers
    // of the topic stay alive, until the participant's 20 s lease ends). Same-host clocks
    // assumed; across machines the age includes their clock offset.
    const char* live = liveliness.lost(e.writer) ? "LOST" : age > kSilentAfterS ? "SILENT" : "yes";
    std::printf("%-40s %-8s %-6s %6.1fs  %s%s\n", id.c_str(), tools::health_name(e.status.health()),
                live, age, e.status.detail().c_str(), counters.c_str());
    const int live_writers =
        static_cast<int>(std::count_if(e.writers.begin(), e.writers.end(), [&](const auto& w) {
          return !liveliness.lost(w.first) && now_s - w.second * 1e-9 <= kSilentAfterS;
        }));
    if (live_writers > 1)
      std::printf(
          "  ^ DUPLICATE: %d live processes report as '%s'; the row shows whichever "
          "wrote last (give each process its own --id)\n",
          live_writers, id.c_str());
  }
  print_ros2(ros2, now_s);
  participant.set_exit_status(kExitOk);
  return kExitOk;
}

}  // namespace

void add_status_command(CLI::App& app, Command& command) {
  auto cfg = std::make_shared<StatusConfig>();
  auto* sub =
      app.add_subcommand("status", "List the ecompass components on the domain with their health");
  component::add_common_options(*sub, cfg->common, /*with_sensor=*/false);
  // status listens for --wait and publishes no status of its own: these would do nothing.
  for (const char* unused : {"--samples", "--duration", "--id"})
    sub->remove_option(sub->get_option(unused));
  sub->add_option("--wait", cfg->wait_s, "Seconds to listen for status samples")
      ->check(component::finite_in(0, 3600, "s"))
      ->capture_default_str();
  sub->callback([cfg, &command] { command.run = [cfg] { return run_status(*cfg); }; });
}

}  // namespace ecompass::cli
