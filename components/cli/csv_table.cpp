#include "csv_table.hpp"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace ecompass::cli {

namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> split(std::string_view line) {
  std::vector<std::string_view> cells;
  std::size_t start = 0;
  while (true) {
    std::size_t comma = line.find(',', start);
    cells.push_back(trim(line.substr(start, comma == std::string_view::npos ? comma : comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return cells;
}

bool parse_number(std::string_view cell, double& out) {
  if (cell.empty() || cell == "nan" || cell == "NaN" || cell == "NAN") {
    out = std::numeric_limits<double>::quiet_NaN();
    return true;
  }
  if (cell.front() == '+') cell.remove_prefix(1);
  auto [ptr, ec] = std::from_chars(cell.data(), cell.data() + cell.size(), out);
  return ec == std::errc() && ptr == cell.data() + cell.size();
}

}  // namespace

std::optional<std::size_t> CsvTable::find(std::string_view name) const {
  for (std::size_t i = 0; i < header.size(); ++i) {
    if (header[i] == name) return i;
  }
  return std::nullopt;
}

const std::vector<double>& CsvTable::column(std::string_view name) const {
  auto i = find(name);
  if (!i) throw std::out_of_range("missing column '" + std::string(name) + "'");
  return columns[*i];
}

std::string CsvTable::missing(const std::vector<std::string>& names) const {
  std::string out;
  for (const auto& n : names) {
    if (!find(n)) out += (out.empty() ? "" : ",") + n;
  }
  return out;
}

std::optional<std::size_t> CsvTable::first_nan(std::string_view name) const {
  const auto& c = column(name);
  for (std::size_t r = 0; r < c.size(); ++r) {
    if (std::isnan(c[r])) return r;
  }
  return std::nullopt;
}

CsvReadResult read_csv(const std::string& path) {
  CsvReadResult result;
  std::ifstream in(path);
  if (!in) {
    result.error = path + ": cannot open: " + std::strerror(errno);
    return result;
  }
  CsvTable table;
  std::string line;
  std::size_t line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!trim(line).empty()) break;
  }
  if (trim(line).empty()) {
    result.error = path + ": empty file (expected a header line)";
    return result;
  }
  for (auto cell : split(line)) {
    std::string name(cell);
    if (name.empty()) {
      result.error = path + ":" + std::to_string(line_no) + ": empty column name in header";
      return result;
    }
    if (table.find(name)) {
      result.error = path + ":" + std::to_string(line_no) + ": duplicate column '" + name + "'";
      return result;
    }
    table.header.push_back(std::move(name));
  }
  table.columns.resize(table.header.size());
  while (std::getline(in, line)) {
    ++line_no;
    if (trim(line).empty()) continue;
    auto cells = split(line);
    if (cells.size() != table.header.size()) {
      result.error = path + ":" + std::to_string(line_no) + ": " + std::to_string(cells.size()) +
                     " cells, header has " + std::to_string(table.header.size());
      return result;
    }
    for (std::size_t c = 0; c < cells.size(); ++c) {
      double v = 0;
      if (!parse_number(cells[c], v)) {
        result.error = path + ":" + std::to_string(line_no) + ": column '" + table.header[c] +
                       "': not a number: '" + std::string(cells[c]) + "'";
        return result;
      }
      table.columns[c].push_back(v);
    }
    table.lines.push_back(line_no);
  }
  result.table = std::move(table);
  return result;
}

std::string write_csv_atomically(const std::string& path, const std::vector<std::string>& header,
                                 const std::vector<std::vector<double>>& columns, int precision) {
  if (header.size() != columns.size()) {
    return path + ": internal error: header and column count differ";
  }
  std::size_t rows = columns.empty() ? 0 : columns.front().size();
  for (const auto& c : columns) {
    if (c.size() != rows) return path + ": internal error: columns of different length";
  }
  std::string out;
  out.reserve(rows * columns.size() * 12 + 64);
  for (std::size_t c = 0; c < header.size(); ++c) {
    out += header[c];
    out += c + 1 < header.size() ? ',' : '\n';
  }
  char buf[64];
  for (std::size_t r = 0; r < rows; ++r) {
    for (std::size_t c = 0; c < columns.size(); ++c) {
      double v = columns[c][r];
      if (!std::isnan(v)) {
        auto res = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, precision);
        out.append(buf, res.ptr);
      }
      out += c + 1 < columns.size() ? ',' : '\n';
    }
  }
  return write_file_atomically(path, out);
}

}  // namespace ecompass::cli
