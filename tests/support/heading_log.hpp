// Follows what `ecompass echo heading --csv` prints, while it runs: each heading row with the
// time the test first saw it (its files are polled), so a test can ask when headings of a kind
// (not stale, calibrated, from one producer) arrived after an event. Arrival times are figures
// to print; they include the polling period (20 ms in eventually(), process.hpp).
#pragma once

#include <chrono>
#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace ecompass::test {

struct HeadingRow {
  std::string sensor_id;
  double stamp_s = 0;       // the heading's stamp (CAN receive time), s since the epoch
  unsigned long flags = 0;  // HEADING_FLAG_*
  std::string producer;
  std::chrono::steady_clock::time_point seen;  // when the test read it
};

class HeadingLog {
 public:
  using Clock = std::chrono::steady_clock;
  explicit HeadingLog(std::string file) : file_(std::move(file)) {}

  // Reads the rows printed since the last poll.
  void poll();
  const std::vector<HeadingRow>& rows() const { return rows_; }
  // Rows seen at or after `since` for which `keep` holds (after a poll).
  std::size_t count(Clock::time_point since, const std::function<bool(const HeadingRow&)>& keep);
  // The first row seen at or after `since` for which `keep` holds.
  std::optional<HeadingRow> first(Clock::time_point since,
                                  const std::function<bool(const HeadingRow&)>& keep);

 private:
  std::string file_;
  std::size_t offset_ = 0;  // bytes of the file already parsed (whole lines only)
  std::vector<std::string> header_;
  std::vector<HeadingRow> rows_;
};

// The wall clock as seconds since the epoch (the time base of heading stamps).
double wall_clock_s();

}  // namespace ecompass::test
