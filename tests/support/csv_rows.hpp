// CSV rows from a child's output: csv_rows() lives in process.hpp (one copy for every test);
// this header keeps the name `Row` the ROS 2 tests use for one row.
#pragma once

#include "process.hpp"

namespace ecompass::test {

using Row = CsvRow;

}  // namespace ecompass::test
