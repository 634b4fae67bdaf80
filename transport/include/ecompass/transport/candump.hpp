// The can-utils log format (candump -l / -L, canplayer input), read and written:
//   (1436509052.249713) can0 123#DEADBEEF          classic, 11-bit id (3 hex digits)
//   (1436509052.249713) can0 12345678#DEADBEEF     29-bit id (8 hex digits)
//   (1436509052.249713) can0 123#R  /  123#R4      remote frame (optional length)
//   (1436509052.249713) can0 123##1DEADBEEF        CAN FD, one hex digit of flags (1 BRS, 2 ESI)
//   (1436509052.249713) can0 20000080#0000000000000000   error frame (CAN_ERR_FLAG in the id)
// Data bytes may be separated by '.', as cansend accepts; a classic frame may carry a raw DLC
// 9..F suffix ("_F"), read and dropped. A trailing direction/annotation field is ignored.
// Malformed lines are reported with their number and skipped, never fatal.
#pragma once

#include <chrono>
#include <cstdint>
#include <fstream>
#include <functional>
#include <istream>
#include <memory>
#include <optional>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

#include "ecompass/transport/can_frame.hpp"

namespace ecompass::transport {

struct CandumpRecord {
  CanFrame frame;         // frame.stamp_ns = the recorded time
  std::string interface;  // e.g. "can0"
};

// Parses the frame part ("123#DEADBEEF", cansend syntax). Returns an error message or empty.
std::string parse_candump_frame(std::string_view text, CanFrame& frame);
// Parses a whole log line. Returns an error message or empty (an empty or comment line is an
// error "empty line" here; CandumpReader skips those silently).
std::string parse_candump_line(std::string_view line, CandumpRecord& record);
// Formats a frame as candump does ("123#DEADBEEF", "12345678##1...", "123#R", error frames with
// the CAN_ERR_FLAG id).
std::string format_candump_frame(const CanFrame& frame);
// "(sec.usec) iface frame": microseconds, as candump -l writes and canplayer expects.
std::string format_candump_line(const CanFrame& frame, std::string_view interface);

struct CandumpLineError {
  std::size_t line = 0;
  std::string message;
};

// Reads records one at a time from a file or stream, skipping (and keeping a list of) malformed
// lines. Blank lines and lines starting with '#' or '//' are skipped silently.
class CandumpReader {
 public:
  // Opens `path`; check ok() / open_error().
  explicit CandumpReader(const std::string& path);
  // Reads from a stream the caller keeps alive.
  explicit CandumpReader(std::istream& in, std::string source = "<stream>");

  bool ok() const { return in_ != nullptr; }
  const std::string& open_error() const { return open_error_; }

  // Next well-formed record; false at end of input.
  bool next(CandumpRecord& record);

  std::size_t lines_read() const { return line_; }
  std::size_t records() const { return records_; }
  std::size_t malformed() const { return malformed_; }
  // The first `kMaxKeptErrors` malformed lines ("source:line: message" via format_error()).
  const std::vector<CandumpLineError>& errors() const { return errors_; }
  std::string format_error(const CandumpLineError& e) const;
  static constexpr std::size_t kMaxKeptErrors = 100;

 private:
  std::unique_ptr<std::ifstream> file_;
  std::istream* in_ = nullptr;
  std::string source_;
  std::string open_error_;
  std::string buffer_;
  std::size_t line_ = 0;
  std::size_t records_ = 0;
  std::size_t malformed_ = 0;
  std::vector<CandumpLineError> errors_;
};

// Writes records in candump -l format.
class CandumpWriter {
 public:
  explicit CandumpWriter(std::ostream& out) : out_(&out) {}
  void write(const CanFrame& frame, std::string_view interface);
  bool ok() const { return static_cast<bool>(*out_); }

 private:
  std::ostream* out_;
};

struct ReplayOptions {
  // false: as fast as possible; true: paced by the recorded timestamps (the first record is sent
  // at once, each next one when its offset from the first has elapsed, divided by `speed`).
  bool paced = false;
  double speed = 1.0;  // > 0; 2.0 replays twice as fast
};

struct ReplayStats {
  std::size_t records = 0;    // given to the sink
  std::size_t malformed = 0;  // skipped lines
  std::chrono::nanoseconds elapsed{0};
  bool stopped = false;       // the sink returned false
};

// Replays every record of `reader` into `sink` (return false to stop). Paced replay sleeps on
// the steady clock against absolute deadlines, so it does not drift.
ReplayStats replay(CandumpReader& reader, const std::function<bool(const CandumpRecord&)>& sink,
                   const ReplayOptions& options = {});

}  // namespace ecompass::transport
