#include "ecompass/component/status_reporter.hpp"

#include <spdlog/spdlog.h>

#include "ecompass/dds/bounded.hpp"
#include "ecompass/dds/time.hpp"
#include "ecompass/dds/topics.hpp"
#include "ecompassPubSubTypes.h"

namespace ecompass::component {

StatusReporter::StatusReporter(dds::Participant& participant, std::string component_id,
                               ComponentKind kind, std::string sensor_id,
                               std::chrono::milliseconds period)
    : component_id_(std::move(component_id)),
      sensor_id_(std::move(sensor_id)),
      kind_(kind),
      period_(period) {
  auto& topic = participant.topic<ComponentStatusPubSubType>(dds::topics::kStatus);
  writer_ = &participant.create_writer(topic, participant.writer_qos("ecompass.status.writer"));
}

bool StatusReporter::report(Health health, const std::string& detail, double progress_pct,
                            const Counters& counters, bool force) {
  const auto now = std::chrono::steady_clock::now();
  if (!force && written_ && now - last_ < period_) return false;
  ComponentStatus s;
  dds::assign_prechecked(s.component_id(), component_id_, "component_id");
  dds::assign_prechecked(s.sensor_id(), sensor_id_, "sensor_id");
  // Details are for people: truncate rather than refuse.
  s.detail(detail.substr(0, TEXT_MAX_LENGTH));
  s.kind(kind_);
  s.health(health);
  s.stamp(dds::to_stamp(dds::wall_clock_ns()));
  s.progress_pct(progress_pct);
  for (const auto& [name, value] : counters) {
    if (s.counters().size() >= MAX_COUNTERS) {
      spdlog::warn("status: more than {} counters, '{}' and later dropped", MAX_COUNTERS, name);
      break;
    }
    Counter c;
    c.name(name.substr(0, 32));
    c.value(value);
    s.counters().push_back(c);
  }
  if (!writer_->write(&s)) {
    spdlog::warn("status: write failed");
    return false;
  }
  last_ = now;
  written_ = true;
  return true;
}

}  // namespace ecompass::component
