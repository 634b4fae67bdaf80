// CSV rows from a child's output (`ecompass echo --csv`, offline commands): the lines after the
// header line that starts with `first_column`, as column -> cell. Log lines between rows (fewer
// cells than the header) are skipped.
#pragma once

#include <map>
#include <string>
#include <vector>

namespace ecompass::test {

using Row = std::map<std::string, std::string>;
std::vector<Row> csv_rows(const std::string& text, const std::string& first_column);

}  // namespace ecompass::test
