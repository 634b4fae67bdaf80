// A DBC reader and a signal codec for what IMU modules ship: messages (BO_), signals (SG_) with
// start bit, length, Intel (@1) or Motorola (@0) byte order, signed/unsigned, factor, offset,
// min, max, unit; 29-bit ids (bit 31 of the DBC id); simple multiplexing (M / mN); value tables
// (VAL_, VAL_TABLE_) and comments (CM_) read and kept; other sections (BA_*, NS_, BS_, BU_, EV_,
// SIG_GROUP_, ...) tolerated and skipped; BA_ "VFrameFormat" marks CAN FD messages.
//
// Malformed input (DbcParseOptions::strict): strict, any malformed statement refuses the file with
// "file:line: why". Tolerant (the default), a malformed statement is skipped and kept in
// DbcDatabase::skipped with its line, what it was and why, and the rest of the file loads: real
// vehicle DBCs often hold one broken comment or value table far from the signals a mapping uses.
// A skipped BO_ takes its SG_ lines with it. Signals that cannot be decoded correctly (overlapping
// another signal, min > max, a factor or offset whose physical range overflows a double, not
// fitting the message) and duplicate messages are skipped the same way. SampleDecoder::create
// refuses a mapping that uses anything skipped, naming the line. A UTF-8 byte order mark is
// ignored; lines may end in LF, CR LF or CR alone.
//
// Bit numbering is the DBC (Vector) convention: bit b is bit (b % 8) of byte (b / 8). An Intel
// signal starts at its least significant bit and grows upwards; a Motorola signal starts at its
// most significant bit and grows towards byte 0's neighbours in big-endian order
// (7,6,...,0,15,14,...). SIG_VALTYPE_ float signals (IEEE 32/64) are supported.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "ecompass/expected.hpp"
#include "ecompass/transport/can_frame.hpp"

namespace ecompass::transport {

enum class ByteOrder { kIntel, kMotorola };
enum class SignalValueType { kInteger, kFloat32, kFloat64 };

struct DbcSignal {
  std::string name;
  unsigned start_bit = 0;  // DBC start bit (see the file comment)
  unsigned length = 1;     // bits, 1..64
  ByteOrder byte_order = ByteOrder::kIntel;
  bool is_signed = false;  // two's complement raw value
  SignalValueType value_type = SignalValueType::kInteger;
  double factor = 1.0;  // physical = raw * factor + offset
  double offset = 0.0;
  double minimum = 0.0;  // physical range; minimum == maximum == 0 means "no range"
  double maximum = 0.0;
  std::string unit;
  std::vector<std::string> receivers;
  bool is_multiplexor = false;                   // "M"
  std::optional<std::uint64_t> multiplex_value;  // "mN": present only when the multiplexor == N
  std::map<std::int64_t, std::string> value_descriptions;  // VAL_
  std::string comment;                                     // CM_ SG_
  int line = 0;                                            // line of the SG_ statement

  bool has_range() const { return !(minimum == 0.0 && maximum == 0.0); }
  // Bytes [first_byte, last_byte] the signal touches.
  unsigned first_byte() const;
  unsigned last_byte() const;
};

struct DbcMessage {
  std::uint32_t id = 0;  // without the DBC bit 31
  bool extended = false;
  bool fd = false;  // CAN FD: BA_ "VFrameFormat" says *_FD, or size > 8
  std::string name;
  unsigned size = 0;  // bytes (DLC in the DBC, up to 64)
  std::string transmitter;
  std::vector<DbcSignal> signals;
  std::string comment;
  int line = 0;

  const DbcSignal* find_signal(std::string_view name) const;
  const DbcSignal* multiplexor() const;  // the "M" signal, if any
};

// A statement left out of a tolerantly loaded database.
struct DbcSkippedStatement {
  int line = 0;                      // its first line
  std::string keyword;               // "CM_", "VAL_", "BO_", "SG_", ... ("" for unexpected text)
  std::string message;               // the message it belongs to or names, when known
  std::vector<std::string> signals;  // the signals it concerns, when known; empty with a message:
                                     // the whole message is in doubt
  std::string reason;                // what was wrong
};

struct DbcDatabase {
  std::vector<DbcMessage> messages;
  std::vector<DbcSkippedStatement> skipped;  // tolerant loading only
  std::string source;                        // the `source` given to parse_dbc (a path)
  std::map<std::string, std::map<std::int64_t, std::string>> value_tables;  // VAL_TABLE_
  std::string comment;  // CM_ "..." of the network

  const DbcMessage* find_message(std::uint32_t id, bool extended) const;
  const DbcMessage* find_message(std::string_view name) const;
  // "source:line: skipped SG_ X of message M: why"
  std::string describe(const DbcSkippedStatement& skipped) const;
  // The warnings a tool prints after a tolerant load: describe() of the first `max_listed`
  // skipped statements, then a count of them all. Empty when nothing was skipped.
  std::vector<std::string> skipped_warnings(std::size_t max_listed = 20) const;
};

struct DbcParseOptions {
  // true: the first malformed statement refuses the whole file (ecompass --strict-dbc).
  // false: malformed statements are skipped and listed in DbcDatabase::skipped.
  bool strict = false;
};

// The database, or "<source>:<line>: what is wrong".
using DbcParseResult = Expected<DbcDatabase>;

// Parses DBC text; `source` names it in error messages (a path or "<string>").
DbcParseResult parse_dbc(std::string_view text, const std::string& source = "<string>",
                         const DbcParseOptions& options = {});
// Reads and parses a DBC file (a folder, a device, a FIFO, a file over
// kMaxDescriptionFileBytes or an unreadable path is an error saying so).
inline constexpr std::size_t kMaxDescriptionFileBytes = std::size_t{64} << 20;  // DBC, mapping
DbcParseResult load_dbc(const std::string& path, const DbcParseOptions& options = {});

// ---- codec -------------------------------------------------------------------------------------
// Raw (unscaled) value of `signal` in `data` (the caller checks that data holds the signal's
// bytes: size > signal.last_byte()). Signed signals are sign-extended.
std::uint64_t extract_raw(const DbcSignal& signal, const std::uint8_t* data);
// Writes the low `signal.length` bits of `raw` into `data`, leaving other bits untouched.
void insert_raw(const DbcSignal& signal, std::uint64_t raw, std::uint8_t* data);
// Physical value from raw (sign, float type, factor and offset applied).
double raw_to_physical(const DbcSignal& signal, std::uint64_t raw);
// Raw value from physical: (value - offset) / factor rounded to nearest, clamped to what the
// signal's bits can hold.
std::uint64_t physical_to_raw(const DbcSignal& signal, double value);

// Physical value of `signal` in `data` of `size` bytes; nullopt when the frame is too short.
std::optional<double> decode_signal(const DbcSignal& signal, const std::uint8_t* data,
                                    std::size_t size);
void encode_signal(const DbcSignal& signal, double value, std::uint8_t* data);

// Decodes every signal of `message` present in `frame` (respecting multiplexing) into
// name -> physical value. Signals that do not fit in frame.len are left out. For tools and
// tests; SampleDecoder uses precompiled plans instead.
std::map<std::string, double> decode_message(const DbcMessage& message, const CanFrame& frame);
// Builds a frame of `message` from name -> physical value (missing signals are 0 raw; a
// multiplexed signal is written only when its multiplexor value selects it). fd is set for an FD
// message (DbcMessage::fd). Throws std::invalid_argument naming an unknown signal name.
CanFrame encode_message(const DbcMessage& message, const std::map<std::string, double>& values);

}  // namespace ecompass::transport
