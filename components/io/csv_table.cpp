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
#include <unordered_set>

#include "time_text.hpp"

namespace ecompass::cli {

namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> split(std::string_view line) {
  std::vector<std::string_view> cells;
  std::size_t start = 0;
  while (true) {
    std::size_t comma = line.find(',', start);
    cells.push_back(
        trim(line.substr(start, comma == std::string_view::npos ? comma : comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return cells;
}

// The cell's value; an empty string when it is one, else why not.
std::string parse_number(std::string_view cell, double& out) {
  if (cell.empty() || cell == "nan" || cell == "NaN" || cell == "NAN") {
    out = std::numeric_limits<double>::quiet_NaN();
    return {};
  }
  if (cell.front() == '+') cell.remove_prefix(1);
  auto [ptr, ec] = std::from_chars(cell.data(), cell.data() + cell.size(), out);
  if (ptr != cell.data() + cell.size() ||
      (ec != std::errc() && ec != std::errc::result_out_of_range))
    return "not a number";
  // 1e400 or 1e-400: a number, but not one a double holds (neither infinity nor 0 is meant).
  if (ec == std::errc::result_out_of_range) return "beyond the range of a double";
  return {};
}

// std::getline with a bound: false at the end of input; `too_long` set (and the rest of the
// line left unread) when the line exceeds `max_bytes`, so a file without newlines (/dev/zero)
// cannot grow memory without bound.
bool read_line(std::istream& in, std::string& line, std::size_t max_bytes, bool& too_long) {
  line.clear();
  too_long = false;
  std::streambuf* buf = in.rdbuf();
  for (;;) {
    const int c = buf->sbumpc();
    if (c == std::char_traits<char>::eof()) return !line.empty();
    if (c == '\n') return true;
    if (line.size() >= max_bytes) {
      too_long = true;
      return true;
    }
    line.push_back(static_cast<char>(c));
  }
}

std::string at_line(const std::string& path, std::size_t line_no) {
  return path + ":" + std::to_string(line_no) + ": ";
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

namespace {

// The header line: names, each once, at most `max_columns`.
Expected<void> read_header(const std::string& path, std::size_t line_no, std::string_view line,
                           const CsvReadOptions& options, CsvTable& table) {
  if (line.substr(0, 3) == "\xEF\xBB\xBF") line.remove_prefix(3);  // UTF-8 byte-order mark
  const auto cells = split(line);
  if (cells.size() > options.max_columns) {
    return Unexpected(at_line(path, line_no) + "header has " + std::to_string(cells.size()) +
                      " columns, more than the " + std::to_string(options.max_columns) +
                      " a table may have");
  }
  std::unordered_set<std::string_view> seen;
  for (auto cell : cells) {
    if (cell.empty()) return Unexpected(at_line(path, line_no) + "empty column name in header");
    if (!seen.insert(cell).second)
      return Unexpected(at_line(path, line_no) + "duplicate column '" + std::string(cell) + "'");
    table.header.emplace_back(cell);
  }
  table.columns.resize(table.header.size());
  for (const std::string& name : options.time_columns) {
    if (table.find(name)) table.times_ns[name];
  }
  return {};
}

Expected<void> read_row(const std::string& path, std::size_t line_no, std::string_view line,
                        CsvTable& table) {
  auto cells = split(line);
  if (cells.size() != table.header.size()) {
    return Unexpected(at_line(path, line_no) + std::to_string(cells.size()) +
                      " cells, header has " + std::to_string(table.header.size()));
  }
  for (std::size_t c = 0; c < cells.size(); ++c) {
    auto time = table.times_ns.find(table.header[c]);
    if (time != table.times_ns.end()) {
      const auto ns = parse_seconds_ns(cells[c]);
      if (!ns) {
        return Unexpected(at_line(path, line_no) +
                          time_refusal("column '" + table.header[c] + "'", cells[c]));
      }
      time->second.push_back(*ns);
      table.columns[c].push_back(static_cast<double>(*ns) * 1e-9);
      continue;
    }
    double v = 0;
    if (const std::string bad = parse_number(cells[c], v); !bad.empty()) {
      return Unexpected(at_line(path, line_no) + "column '" + table.header[c] + "': " + bad +
                        ": '" + std::string(cells[c]) + "'");
    }
    table.columns[c].push_back(v);
  }
  table.lines.push_back(line_no);
  return {};
}

}  // namespace

Expected<CsvTable> read_csv(const std::string& path, const CsvReadOptions& options) {
  // A folder opens as a stream on Linux, and its first read throws from the stream buffer.
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    return Unexpected(path + ": is a folder, not a CSV file");
  std::ifstream in(path, std::ios::binary);
  if (!in) return Unexpected(path + ": cannot open: " + std::strerror(errno));
  CsvTable table;
  std::string line;
  std::size_t line_no = 0;
  bool too_long = false, header_done = false;
  while (read_line(in, line, options.max_line_bytes, too_long)) {
    ++line_no;
    if (too_long) {
      return Unexpected(at_line(path, line_no) + "line longer than " +
                        std::to_string(options.max_line_bytes) +
                        " bytes (not a CSV of this project)");
    }
    if (trim(line).empty() || (!header_done && trim(line) == "\xEF\xBB\xBF")) continue;
    const auto read = header_done ? read_row(path, line_no, line, table)
                                  : read_header(path, line_no, trim(line), options, table);
    if (!read) return Unexpected(read.error());
    header_done = true;
  }
  if (in.bad()) return Unexpected(path + ": read failed");
  if (!header_done) return Unexpected(path + ": empty file (expected a header line)");
  return table;
}

void append_csv_header(std::string& out, const std::vector<std::string>& header) {
  for (std::size_t c = 0; c < header.size(); ++c) {
    out += header[c];
    out += c + 1 < header.size() ? ',' : '\n';
  }
}

void append_csv_cell(std::string& out, double value, int precision) {
  if (std::isnan(value)) return;
  char buf[64];
  auto res = std::to_chars(buf, buf + sizeof buf, value, std::chars_format::general, precision);
  out.append(buf, res.ptr);
}

std::string format_csv(const std::vector<std::string>& header,
                       const std::vector<std::vector<double>>& columns, int precision,
                       const std::map<std::size_t, std::vector<std::int64_t>>& times_ns) {
  if (header.size() != columns.size())
    throw std::invalid_argument("CSV: header and column count differ");
  const std::size_t rows = columns.empty() ? 0 : columns.front().size();
  for (const auto& c : columns) {
    if (c.size() != rows) throw std::invalid_argument("CSV: columns of different length");
  }
  for (const auto& [index, t] : times_ns) {
    if (index >= columns.size() || t.size() != rows)
      throw std::invalid_argument("CSV: time column does not fit");
  }
  std::string out;
  out.reserve(rows * columns.size() * 12 + 64);
  append_csv_header(out, header);
  std::vector<const std::vector<std::int64_t>*> time_of(columns.size(), nullptr);
  for (const auto& [index, t] : times_ns) time_of[index] = &t;
  for (std::size_t r = 0; r < rows; ++r) {
    for (std::size_t c = 0; c < columns.size(); ++c) {
      if (time_of[c] != nullptr)
        out += format_seconds_ns((*time_of[c])[r]);
      else
        append_csv_cell(out, columns[c][r], precision);
      out += c + 1 < columns.size() ? ',' : '\n';
    }
  }
  return out;
}

Expected<void> write_csv_atomically(const std::string& path, const std::vector<std::string>& header,
                                    const std::vector<std::vector<double>>& columns,
                                    int precision) {
  try {
    return write_file_atomically(path, format_csv(header, columns, precision));
  } catch (const std::invalid_argument& e) {
    return Unexpected(path + ": internal error: " + e.what());
  }
}

}  // namespace ecompass::cli
