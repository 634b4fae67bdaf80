#include "heading_log.hpp"

#include <sstream>

#include "process.hpp"

namespace ecompass::test {
namespace {
std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> cells;
  std::istringstream in(line);
  for (std::string cell; std::getline(in, cell, ',');) cells.push_back(cell);
  return cells;
}

int column(const std::vector<std::string>& header, const std::string& name) {
  for (std::size_t i = 0; i < header.size(); ++i) {
    if (header[i] == name) return static_cast<int>(i);
  }
  return -1;
}
}  // namespace

void HeadingLog::poll() {
  const std::string text = read_text(file_);
  const std::size_t end = text.rfind('\n');
  if (end == std::string::npos || end + 1 <= offset_) return;
  std::istringstream in(text.substr(offset_, end + 1 - offset_));
  offset_ = end + 1;
  const auto now = Clock::now();
  for (std::string line; std::getline(in, line);) {
    if (header_.empty()) {
      if (line.rfind("sensor_id,", 0) == 0) header_ = split_csv(line);
      continue;
    }
    const auto cells = split_csv(line);
    const int stamp = column(header_, "stamp_s"), flags = column(header_, "status_flags"),
              producer = column(header_, "producer");
    if (cells.size() != header_.size() || stamp < 0 || flags < 0 || producer < 0) continue;
    HeadingRow row;
    row.sensor_id = cells[0];
    row.stamp_s = std::strtod(cells[stamp].c_str(), nullptr);
    row.flags = std::strtoul(cells[flags].c_str(), nullptr, 10);
    row.producer = cells[producer];
    row.seen = now;
    rows_.push_back(std::move(row));
  }
}

std::size_t HeadingLog::count(Clock::time_point since,
                              const std::function<bool(const HeadingRow&)>& keep) {
  poll();
  std::size_t n = 0;
  for (const auto& r : rows_) n += (r.seen >= since && keep(r)) ? 1 : 0;
  return n;
}

std::optional<HeadingRow> HeadingLog::first(Clock::time_point since,
                                            const std::function<bool(const HeadingRow&)>& keep) {
  poll();
  for (const auto& r : rows_) {
    if (r.seen >= since && keep(r)) return r;
  }
  return std::nullopt;
}

double wall_clock_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

}  // namespace ecompass::test
