// Publishes a component's ComponentStatus (health, detail, progress, named counters) on
// ecompass/status, durable KEEP_LAST 1 per component, at most once per period unless forced.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "ecompass.h"
#include "ecompass/dds/participant.hpp"

namespace ecompass::component {

using Counters = std::vector<std::pair<std::string, std::uint64_t>>;

class StatusReporter {
 public:
  StatusReporter(dds::Participant& participant, std::string component_id, ComponentKind kind,
                 std::string sensor_id,
                 std::chrono::milliseconds period = std::chrono::milliseconds(1000));

  // Whether report() would write now (lets callers skip building an expensive status).
  bool due() const { return !written_ || std::chrono::steady_clock::now() - last_ >= period_; }
  // Writes when `force` or the period has elapsed since the last write. Returns true if written.
  bool report(Health health, const std::string& detail, double progress_pct,
              const Counters& counters, bool force = false);

 private:
  eprosima::fastdds::dds::DataWriter* writer_;
  std::string component_id_, sensor_id_;
  ComponentKind kind_;
  std::chrono::milliseconds period_;
  std::chrono::steady_clock::time_point last_{};
  bool written_ = false;
};

}  // namespace ecompass::component
