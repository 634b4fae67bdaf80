// The status counters of refused input, named alike in every component that serves sensor
// modules: the cores' input check (fusion/input_check.hpp) and the SensorTable's id refusals.
#pragma once

#include "ecompass/component/status_reporter.hpp"
#include "ecompass/dds/sensor_table.hpp"
#include "ecompass/fusion/input_check.hpp"

namespace ecompass::dds {

inline void add_refusal_counters(const fusion::InputRejections& r, const SensorTableCounters& t,
                                 component::Counters& c) {
  c.emplace_back("non_finite", r.non_finite);
  c.emplace_back("value_out_of_range", r.value_out_of_range);
  c.emplace_back("time_out_of_range", r.time_out_of_range);
  c.emplace_back("time_not_increasing", r.time_not_increasing);
  c.emplace_back("time_in_future", r.time_in_future);
  c.emplace_back("other_sensor", t.other_sensor);
  c.emplace_back("bad_sensor_id", t.bad_sensor_id);
  c.emplace_back("sensors_refused", t.sensors_refused);
}

}  // namespace ecompass::dds
