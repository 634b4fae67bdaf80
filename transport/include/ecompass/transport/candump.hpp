// The can-utils log format (candump -l / -L, canplayer input), read and written:
//   (1436509052.249713) can0 123#DEADBEEF          classic, 11-bit id (3 hex digits)
//   (1436509052.249713) can0 12345678#DEADBEEF     29-bit id (8 hex digits)
//   (1436509052.249713) can0 123#R  /  123#R4      remote frame (optional length)
//   (1436509052.249713) can0 123##1DEADBEEF        CAN FD, one hex digit of flags (1 BRS, 2 ESI)
//   (1436509052.249713) can0 20000080#0000000000000000   error frame (CAN_ERR_FLAG in the id)
// Data bytes may be separated by '.', as cansend accepts; a classic frame may carry a raw DLC
// 9..F suffix ("_F"), read and dropped. A trailing direction/annotation field is ignored.
// Malformed lines are reported with their number and skipped, never fatal.
//
// Time (the project's time rules, deploy/can/README.md "Time"): the stamp is parsed from its
// decimal text to integer ns exactly (up to 9 fraction digits); a stamp outside 0 ..
// 4,102,444,800 s makes the line malformed (named with its value). Per stream (interface + CAN id)
// stamps must strictly increase: a record stamped at or before the previous record of its stream
// is dropped and counted (time_not_increasing(), the first one kept with its line), so a block
// replayed into a log is not decoded twice. A line longer than kMaxLineBytes ends the reading
// with a fatal error (a candump line is under 300 bytes; /dev/zero or a binary file is not a log),
// so memory stays bounded whatever the input.
#pragma once

#include <cstdint>
#include <fstream>
#include <functional>
#include <istream>
#include <memory>
#include <optional>
#include <ostream>
#include <string>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

#include "ecompass/expected.hpp"
#include "ecompass/transport/can_frame.hpp"

namespace ecompass::transport {

struct CandumpRecord {
  CanFrame frame;         // frame.stamp_ns = the recorded time
  std::string interface;  // e.g. "can0"
};

// Two records are of one stream, the unit the time rule holds for (each stream's stamps must
// increase): the same interface, CAN id, id format and error flag.
bool same_stream(const CandumpRecord& a, const CandumpRecord& b);

// Parses the frame part ("123#DEADBEEF", cansend syntax), or says what is wrong with it.
Expected<CanFrame> parse_candump_frame(std::string_view text);
// Parses a whole log line, or says what is wrong with it (an empty or comment line is an error
// "empty line" here; CandumpReader skips those silently).
Expected<CandumpRecord> parse_candump_line(std::string_view line);
// Formats a frame as candump does ("123#DEADBEEF", "12345678##1...", "123#R", error frames with
// the CAN_ERR_FLAG id).
std::string format_candump_frame(const CanFrame& frame);
// "(sec.usec) iface frame": microseconds, as candump -l writes and canplayer expects.
std::string format_candump_line(const CanFrame& frame, std::string_view interface);
// Why `name` cannot be written as the interface field of a log line (empty when it can): empty,
// longer than 15 bytes (Linux IFNAMSIZ), or holding white space, a control character, '#', '('
// or ')' (the reader splits fields at white space; such a line would not read back).
std::string candump_interface_error(std::string_view name);

struct CandumpLineError {
  std::size_t line = 0;
  std::string message;
};

// What CandumpReader::read() found.
enum class CandumpReadStatus {
  kRecord,  // `record` holds the next well-formed record
  kEnd,     // end of input, or a fatal error (fatal_error() not empty)
  kBudget,  // `max_lines` lines read without a record; call again (lets a caller poll signals)
};

// Reads records one at a time from a file or stream, skipping (and keeping a list of) malformed
// lines and records whose stamp does not increase in their stream. Blank lines and lines starting
// with '#' or '//' are skipped silently.
class CandumpReader {
 public:
  // Longest line accepted; a longer one is a fatal error (fatal_error()).
  static constexpr std::size_t kMaxLineBytes = 4096;

  // Opens `path`; check ok() / open_error().
  explicit CandumpReader(const std::string& path);
  // Reads from a stream the caller keeps alive.
  explicit CandumpReader(std::istream& in, std::string source = "<stream>");

  bool ok() const { return in_ != nullptr; }
  const std::string& open_error() const { return open_error_; }

  // Next well-formed record; false at end of input or on a fatal error.
  bool next(CandumpRecord& record);
  // The same, reading at most `max_lines` lines before it returns kBudget.
  CandumpReadStatus read(CandumpRecord& record, std::size_t max_lines);
  // read() in two steps, for a consumer that must decode a stream's record before the time rule
  // meets the stream's next one (so that take_back() works): the next well-formed record, not yet
  // checked; then the time rule on it (false: dropped and counted), before any further read.
  CandumpReadStatus read_unchecked(CandumpRecord& record, std::size_t max_lines);
  bool admit(const CandumpRecord& record);
  // "source:line: why": the reading stopped before the end (an over-long line). Empty otherwise.
  const std::string& fatal_error() const { return fatal_error_; }

  std::size_t lines_read() const { return line_; }
  std::size_t records() const { return records_; }
  std::size_t malformed() const { return malformed_; }
  // Records dropped because their stamp was not after the previous record of their stream
  // (interface + CAN id), and the first of them ("source:line: ..." via format_error()).
  std::size_t time_not_increasing() const { return time_not_increasing_; }
  const std::optional<CandumpLineError>& first_time_not_increasing() const {
    return first_time_not_increasing_;
  }
  // The record last read for `record`'s stream was refused by what decodes it (its CRC, alive
  // counter or length failed): untrusted, it must not set its stream's clock, or one corrupt
  // frame stamped far ahead drops the rest of its stream. The stream's last stamp goes back to
  // the record before it, unless a later record of the stream has been read since.
  void take_back(const CandumpRecord& record);
  // Non-empty ("source: interface id: N of M records dropped ...") when a stream that `counts`
  // (given its interface and a frame of it) lost more records to time_not_increasing than it
  // kept: its time is broken (a block pasted out of order, one valid frame stamped far ahead),
  // and what is left of it is not the recording.
  using StreamFilter = std::function<bool(const std::string& interface, const CanFrame& frame)>;
  std::string time_order_error(const StreamFilter& counts) const;
  // The first `kMaxKeptErrors` malformed lines ("source:line: message" via format_error()).
  const std::vector<CandumpLineError>& errors() const { return errors_; }
  std::string format_error(const CandumpLineError& e) const;
  static constexpr std::size_t kMaxKeptErrors = 100;

 private:
  std::unique_ptr<std::ifstream> file_;
  std::istream* in_ = nullptr;
  std::string source_;
  std::string open_error_;
  enum class LineStatus { kLine, kEnd, kTooLong };
  LineStatus read_line();
  // True when `record` is stamped after the previous record of its stream (and remembers it).
  bool stamp_increases(const CandumpRecord& record);

  std::string buffer_;
  std::string fatal_error_;
  std::size_t line_ = 0;
  std::size_t records_ = 0;
  std::size_t malformed_ = 0;
  std::size_t time_not_increasing_ = 0;
  std::optional<CandumpLineError> first_time_not_increasing_;
  std::vector<CandumpLineError> errors_;
  // Last stamp and its line per stream (same_stream); key = interface index << 32 | flags | id.
  struct StreamLast {
    std::int64_t stamp_ns = 0;
    std::size_t line = 0;
    std::optional<std::pair<std::int64_t, std::size_t>> before;  // stamp, line; for take_back
    std::size_t kept = 1;
    std::size_t dropped = 0;
    std::string interface;  // and a frame of the stream, for time_order_error()
    CanFrame frame;
  };
  std::uint64_t stream_key(const CandumpRecord& record);
  std::unordered_map<std::string, std::uint32_t> interfaces_;
  std::unordered_map<std::uint64_t, StreamLast> last_of_stream_;
  std::string last_interface_;
  std::uint32_t last_interface_index_ = 0;
};

// Writes records in candump -l format.
class CandumpWriter {
 public:
  explicit CandumpWriter(std::ostream& out) : out_(&out) {}
  // Throws std::invalid_argument for an interface name that would not read back
  // (candump_interface_error()) or a stamp outside the valid range (is_valid_stamp()).
  void write(const CanFrame& frame, std::string_view interface);
  bool ok() const { return static_cast<bool>(*out_); }

 private:
  std::ostream* out_;
};

}  // namespace ecompass::transport
