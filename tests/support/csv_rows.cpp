#include "csv_rows.hpp"

#include <sstream>

namespace ecompass::test {

namespace {
std::vector<std::string> split_cells(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream s(line);
  while (std::getline(s, cell, ',')) out.push_back(cell);
  return out;
}
}  // namespace

std::vector<Row> csv_rows(const std::string& text, const std::string& first_column) {
  std::vector<Row> rows;
  std::vector<std::string> header;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    if (header.empty()) {
      if (line.rfind(first_column + ",", 0) == 0) header = split_cells(line);
      continue;
    }
    const auto cells = split_cells(line);
    if (cells.size() < header.size()) continue;
    Row r;
    for (std::size_t i = 0; i < header.size(); ++i) r[header[i]] = cells[i];
    rows.push_back(std::move(r));
  }
  return rows;
}

}  // namespace ecompass::test
