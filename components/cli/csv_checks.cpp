#include "csv_checks.hpp"

#include <fmt/format.h>

#include <cmath>

#include "ecompass/fusion/fusion_core.hpp"
#include "time_text.hpp"

namespace ecompass::cli {

Expected<void> check_time_increases(const std::string& path, const CsvTable& t,
                                    std::string_view column) {
  const auto it = t.times_ns.find(column);
  if (it == t.times_ns.end()) return {};
  const std::vector<std::int64_t>& ns = it->second;
  for (std::size_t i = 1; i < ns.size(); ++i) {
    if (ns[i] > ns[i - 1]) continue;
    return Unexpected(path + ":" + std::to_string(t.lines[i]) + ": time is not increasing (" +
                      std::string(column) + " " + format_seconds_ns(ns[i]) + " after " +
                      format_seconds_ns(ns[i - 1]) + "; " + std::string(column) +
                      " is read to the nanosecond)");
  }
  return {};
}

SensorColumns accelerometer_columns() {
  return {
      {"acc_x", "acc_y", "acc_z"}, fusion::FusionCoreParams{}.max_abs_specific_force_mps2, "m/s^2"};
}
SensorColumns magnetometer_columns() {
  return {{"mag_x", "mag_y", "mag_z"}, fusion::FusionCoreParams{}.max_abs_field_uT, "uT"};
}
SensorColumns gyroscope_columns() {
  return {{"gyr_x", "gyr_y", "gyr_z"}, fusion::FusionCoreParams{}.max_abs_rate_radps, "rad/s"};
}

Expected<void> check_value_bounds(const std::string& path, const CsvTable& t,
                                  const std::vector<SensorColumns>& sensors) {
  for (const SensorColumns& sensor : sensors) {
    for (const std::string& name : sensor.names) {
      const std::vector<double>& c = t.column(name);
      for (std::size_t i = 0; i < c.size(); ++i) {
        if (!(std::abs(c[i]) > sensor.bound)) continue;  // within, or NaN (an absent sample)
        return Unexpected(path + ":" + std::to_string(t.lines[i]) + ": " + name + " = " +
                          fmt::format("{:g}", c[i]) + " is beyond +-" +
                          fmt::format("{:g}", sensor.bound) + " " + sensor.unit +
                          ", what no sensor reads (a unit mixed up?)");
      }
    }
  }
  return {};
}

}  // namespace ecompass::cli
