// `ecompass status`: the components on the domain and their health, from the durable
// ecompass/status topic (each component's newest status arrives at once), plus liveliness: a
// component whose status writer loses liveliness while we listen (killed, hung, cut off; lease
// 2 s in deploy/profiles) is shown as LOST, one whose last status is older than three report
// periods as SILENT.
#include <cstdio>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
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
  };
  std::map<std::string, Entry> components;
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(static_cast<int>(cfg.wait_s * 1000));
  while (std::chrono::steady_clock::now() < deadline) {
    reader.wait_for_unread_message(eprosima::fastrtps::Duration_t(0, 100000000));
    ComponentStatus s;
    eprosima::fastdds::dds::SampleInfo info;
    while (reader.take_next_sample(&s, &info) == ReturnCode_t::RETCODE_OK) {
      if (info.valid_data) components[s.component_id().to_string()] = {s, info.publication_handle};
    }
  }
  if (components.empty()) {
    std::printf("no ecompass components found on domain %d within %.1f s\n",
                participant.config().domain_id, cfg.wait_s);
    return kExitFailure;
  }
  const double now_s = dds::wall_clock_ns() * 1e-9;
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
  }
  return kExitOk;
}

}  // namespace

void add_status_command(CLI::App& app, Command& command) {
  auto cfg = std::make_shared<StatusConfig>();
  auto* sub =
      app.add_subcommand("status", "List the ecompass components on the domain with their health");
  component::add_common_options(*sub, cfg->common, /*with_sensor=*/false);
  sub->add_option("--wait", cfg->wait_s, "Seconds to listen for status samples")
      ->check(component::finite_in(0, 3600, "s"))
      ->capture_default_str();
  sub->callback([cfg, &command] { command.run = [cfg] { return run_status(*cfg); }; });
}

}  // namespace ecompass::cli
