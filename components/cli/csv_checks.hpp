// Checks the offline commands (`fuse`, `calibrate`) make of a CSV of sensor readings before they
// use it, each error naming the file and line: the README's time rules and the value bounds the
// live components refuse a sample by.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "csv_table.hpp"
#include "ecompass/expected.hpp"

namespace ecompass::cli {

// Time rule 3 (README "Time rules"): the time column strictly increases. Passes a table without
// that column (`calibrate` takes readings without time).
Expected<void> check_time_increases(const std::string& path, const CsvTable& t,
                                    std::string_view column = "t_s");

// One sensor's three columns and the bound no reading of it exceeds.
struct SensorColumns {
  std::vector<std::string> names;
  double bound = 0.0;
  const char* unit = "";
};
// The live fusion's bounds (FusionCoreParams): a unit mixed up (a field in nT or T, a rate in
// deg/s beyond 100 rad/s) or a broken row used to give a plausible answer, exit 0.
SensorColumns accelerometer_columns();
SensorColumns magnetometer_columns();
SensorColumns gyroscope_columns();

// Every value of `sensors` within its bound; NaN passes (an absent sample, the caller's rule),
// infinity does not.
Expected<void> check_value_bounds(const std::string& path, const CsvTable& t,
                                  const std::vector<SensorColumns>& sensors);

}  // namespace ecompass::cli
