// A DBC reader and a signal codec for what IMU modules ship: messages (BO_), signals (SG_) with
// start bit, length, Intel (@1) or Motorola (@0) byte order, signed/unsigned, factor, offset,
// min, max, unit; 29-bit ids (bit 31 of the DBC id); simple multiplexing (M / mN); value tables
// (VAL_, VAL_TABLE_) and comments (CM_) read and kept; other sections (BA_*, NS_, BS_, BU_, EV_,
// SIG_GROUP_, ...) tolerated and skipped. A malformed file gives an error naming the line.
//
// Bit numbering is the DBC (Vector) convention: bit b is bit (b % 8) of byte (b / 8). An Intel
// signal starts at its least significant bit and grows upwards; a Motorola signal starts at its
// most significant bit and grows towards byte 0's neighbours in big-endian order
// (7,6,...,0,15,14,...). SIG_VALTYPE_ float signals (IEEE 32/64) are supported.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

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
  double factor = 1.0;     // physical = raw * factor + offset
  double offset = 0.0;
  double minimum = 0.0;    // physical range; minimum == maximum == 0 means "no range"
  double maximum = 0.0;
  std::string unit;
  std::vector<std::string> receivers;
  bool is_multiplexor = false;           // "M"
  std::optional<std::uint64_t> multiplex_value;  // "mN": present only when the multiplexor == N
  std::map<std::int64_t, std::string> value_descriptions;  // VAL_
  std::string comment;                   // CM_ SG_
  int line = 0;                          // line of the SG_ statement

  bool has_range() const { return !(minimum == 0.0 && maximum == 0.0); }
  // Bytes [first_byte, last_byte] the signal touches.
  unsigned first_byte() const;
  unsigned last_byte() const;
};

struct DbcMessage {
  std::uint32_t id = 0;  // without the DBC bit 31
  bool extended = false;
  std::string name;
  unsigned size = 0;     // bytes (DLC in the DBC, up to 64)
  std::string transmitter;
  std::vector<DbcSignal> signals;
  std::string comment;
  int line = 0;

  const DbcSignal* find_signal(std::string_view name) const;
  const DbcSignal* multiplexor() const;  // the "M" signal, if any
};

struct DbcDatabase {
  std::vector<DbcMessage> messages;
  std::map<std::string, std::map<std::int64_t, std::string>> value_tables;  // VAL_TABLE_
  std::string comment;  // CM_ "..." of the network

  const DbcMessage* find_message(std::uint32_t id, bool extended) const;
  const DbcMessage* find_message(std::string_view name) const;
};

struct DbcParseResult {
  std::optional<DbcDatabase> database;
  std::string error;  // "<source>:<line>: what is wrong" when database is empty
};

// Parses DBC text; `source` names it in error messages (a path or "<string>").
DbcParseResult parse_dbc(std::string_view text, const std::string& source = "<string>");
// Reads and parses a DBC file.
DbcParseResult load_dbc(const std::string& path);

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
// multiplexed signal is written only when its multiplexor value selects it). fd is set when
// size > 8. Throws std::invalid_argument naming an unknown signal name.
CanFrame encode_message(const DbcMessage& message, const std::map<std::string, double>& values);

}  // namespace ecompass::transport
