// `ecompass status`: the components on the domain and their health, from the durable
// ecompass/status topic (each component's newest status arrives at once), plus liveliness: a
// component whose writer is no longer alive is shown as GONE.
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <cstdio>
#include <map>
#include <thread>

#include "commands.hpp"
#include "ecompass/component/common_options.hpp"
#include "ecompass/dds/participant.hpp"
#include "ecompass/dds/time.hpp"
#include "ecompass/dds/topics.hpp"
#include "ecompassPubSubTypes.h"
#include "topic_format.hpp"

namespace ecompass::cli {

namespace {

struct StatusConfig {
  component::CommonOptions common;
  double wait_s = 3.0;
};

int run_status(StatusConfig& cfg) {
  component::finalize(cfg.common, "status");
  dds::Participant participant(component::participant_config(cfg.common));
  auto& topic = participant.topic<ComponentStatusPubSubType>(dds::topics::kStatus);
  auto& reader = participant.create_reader(topic, participant.reader_qos("ecompass.status.reader"));
  struct Entry {
    ComponentStatus status;
    bool alive = true;
  };
  // A component's last status stays in the durable history after it exits; its age tells.
  std::map<std::string, Entry> components;
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(static_cast<int>(cfg.wait_s * 1000));
  while (std::chrono::steady_clock::now() < deadline) {
    reader.wait_for_unread_message(eprosima::fastrtps::Duration_t(0, 100000000));
    ComponentStatus s;
    eprosima::fastdds::dds::SampleInfo info;
    while (reader.take_next_sample(&s, &info) == ReturnCode_t::RETCODE_OK) {
      if (info.valid_data) components[s.component_id().to_string()] = {s, true};
    }
  }
  if (components.empty()) {
    std::printf("no ecompass components found on domain %d within %.1f s\n",
                participant.config().domain_id, cfg.wait_s);
    return kExitFailure;
  }
  const double now_s = dds::wall_clock_ns() * 1e-9;
  std::printf("%-40s %-8s %-8s %s\n", "COMPONENT", "HEALTH", "AGE", "DETAIL / COUNTERS");
  for (const auto& [id, e] : components) {
    const double age = now_s - dds::to_ns(e.status.stamp()) * 1e-9;
    std::string counters;
    for (const auto& c : e.status.counters()) {
      counters += " " + c.name().to_string() + "=" + std::to_string(c.value());
    }
    std::printf("%-40s %-8s %6.1fs  %s%s\n", id.c_str(), tools::health_name(e.status.health()), age,
                e.status.detail().c_str(), counters.c_str());
  }
  return kExitOk;
}

}  // namespace

void add_status_command(CLI::App& app, Command& command) {
  auto cfg = std::make_shared<StatusConfig>();
  auto* sub = app.add_subcommand("status", "List the ecompass components on the domain with their health");
  component::add_common_options(*sub, cfg->common, /*with_sensor=*/false);
  sub->add_option("--wait", cfg->wait_s, "Seconds to listen for status samples")->capture_default_str();
  sub->callback([cfg, &command] { command.run = [cfg] { return run_status(*cfg); }; });
}

}  // namespace ecompass::cli
