#include "ecompass/transport/dbc.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>

#include "ecompass/printable.hpp"
#include "ecompass/regular_file.hpp"

namespace ecompass::transport {

// ---- bit layout ---------------------------------------------------------------------------------
namespace {

// Big-endian linear index of a Motorola signal's most significant bit: index q is bit 7 - q % 8 of
// byte q / 8, so consecutive indices walk the frame in network order.
unsigned motorola_msb_index(unsigned start_bit) {
  return (start_bit / 8) * 8 + (7 - start_bit % 8);
}

std::uint64_t field_mask(unsigned length) {
  return length >= 64 ? ~std::uint64_t{0} : ((std::uint64_t{1} << length) - 1);
}

// Walks the bytes a signal touches, least significant part first: calls f(byte_index, shift)
// where the byte's bit 0 holds raw bit `shift` (shift < 0: the byte's low bits are not part of
// the signal).
template <typename F>
void for_each_byte(const DbcSignal& s, F&& f) {
  if (s.byte_order == ByteOrder::kIntel) {
    const unsigned first = s.start_bit / 8;
    const int shift0 = static_cast<int>(s.start_bit % 8);
    const unsigned nbytes = (static_cast<unsigned>(shift0) + s.length + 7) / 8;
    for (unsigned k = 0; k < nbytes; ++k) f(first + k, static_cast<int>(8 * k) - shift0);
  } else {
    const unsigned msb = motorola_msb_index(s.start_bit);
    const unsigned lsb = msb + s.length - 1;
    const unsigned last = lsb / 8;
    const unsigned first = msb / 8;
    const int rshift = static_cast<int>(7 - lsb % 8);
    for (unsigned k = 0; k <= last - first; ++k) f(last - k, static_cast<int>(8 * k) - rshift);
  }
}

}  // namespace

unsigned DbcSignal::first_byte() const {
  return byte_order == ByteOrder::kIntel ? start_bit / 8 : motorola_msb_index(start_bit) / 8;
}
unsigned DbcSignal::last_byte() const {
  return byte_order == ByteOrder::kIntel ? (start_bit + length - 1) / 8
                                         : (motorola_msb_index(start_bit) + length - 1) / 8;
}

std::uint64_t extract_raw(const DbcSignal& s, const std::uint8_t* data) {
  std::uint64_t raw = 0;
  for_each_byte(s, [&](unsigned byte, int shift) {
    const std::uint64_t b = data[byte];
    if (shift < 0) {
      raw |= b >> (-shift);
    } else if (shift < 64) {
      raw |= b << shift;
    }
  });
  const std::uint64_t mask = field_mask(s.length);
  raw &= mask;
  if (s.is_signed && s.length < 64 && (raw >> (s.length - 1)) & 1u) raw |= ~mask;
  return raw;
}

void insert_raw(const DbcSignal& s, std::uint64_t raw, std::uint8_t* data) {
  const std::uint64_t mask = field_mask(s.length);
  raw &= mask;
  for_each_byte(s, [&](unsigned byte, int shift) {
    std::uint64_t v, m;
    if (shift < 0) {
      v = raw << (-shift);
      m = mask << (-shift);
    } else if (shift < 64) {
      v = raw >> shift;
      m = mask >> shift;
    } else {
      return;
    }
    const auto mb = static_cast<std::uint8_t>(m & 0xFFu);
    data[byte] = static_cast<std::uint8_t>((data[byte] & ~mb) | (v & mb));
  });
}

double raw_to_physical(const DbcSignal& s, std::uint64_t raw) {
  double value;
  switch (s.value_type) {
    case SignalValueType::kFloat32: {
      const auto bits = static_cast<std::uint32_t>(raw);
      float f;
      std::memcpy(&f, &bits, sizeof f);
      value = static_cast<double>(f);
      break;
    }
    case SignalValueType::kFloat64:
      std::memcpy(&value, &raw, sizeof value);
      break;
    default:
      value = s.is_signed ? static_cast<double>(static_cast<std::int64_t>(raw))
                          : static_cast<double>(raw);
  }
  return value * s.factor + s.offset;
}

std::uint64_t physical_to_raw(const DbcSignal& s, double value) {
  const double scaled = (value - s.offset) / s.factor;
  if (s.value_type == SignalValueType::kFloat32) {
    const auto f = static_cast<float>(scaled);
    std::uint32_t bits;
    std::memcpy(&bits, &f, sizeof bits);
    return bits;
  }
  if (s.value_type == SignalValueType::kFloat64) {
    std::uint64_t bits;
    std::memcpy(&bits, &scaled, sizeof bits);
    return bits;
  }
  double r = std::nearbyint(scaled);
  if (std::isnan(r)) r = 0.0;
  if (s.is_signed) {
    const double lo = -std::ldexp(1.0, static_cast<int>(s.length) - 1);
    const double hi = std::ldexp(1.0, static_cast<int>(s.length) - 1) - 1.0;
    r = std::clamp(r, lo, hi);
    const auto v = s.length >= 64 && r >= 9.2e18 ? INT64_MAX : static_cast<std::int64_t>(r);
    return static_cast<std::uint64_t>(v) & field_mask(s.length);
  }
  const double hi = std::ldexp(1.0, static_cast<int>(s.length)) - 1.0;
  r = std::clamp(r, 0.0, hi);
  if (s.length >= 64 && r >= 1.8e19) return ~std::uint64_t{0};
  return static_cast<std::uint64_t>(r);
}

std::optional<double> decode_signal(const DbcSignal& s, const std::uint8_t* data,
                                    std::size_t size) {
  if (size <= s.last_byte()) return std::nullopt;
  return raw_to_physical(s, extract_raw(s, data));
}

void encode_signal(const DbcSignal& s, double value, std::uint8_t* data) {
  insert_raw(s, physical_to_raw(s, value), data);
}

const DbcSignal* DbcMessage::find_signal(std::string_view n) const {
  for (const auto& s : signals)
    if (s.name == n) return &s;
  return nullptr;
}
const DbcSignal* DbcMessage::multiplexor() const {
  for (const auto& s : signals)
    if (s.is_multiplexor) return &s;
  return nullptr;
}
const DbcMessage* DbcDatabase::find_message(std::uint32_t id, bool extended) const {
  for (const auto& m : messages)
    if (m.id == id && m.extended == extended) return &m;
  return nullptr;
}
const DbcMessage* DbcDatabase::find_message(std::string_view n) const {
  for (const auto& m : messages)
    if (m.name == n) return &m;
  return nullptr;
}

std::map<std::string, double> decode_message(const DbcMessage& message, const CanFrame& frame) {
  std::map<std::string, double> out;
  std::optional<std::uint64_t> mux;
  if (const DbcSignal* m = message.multiplexor(); m && frame.len > m->last_byte())
    mux = extract_raw(*m, frame.data.data()) & field_mask(m->length);
  for (const auto& s : message.signals) {
    if (s.multiplex_value && (!mux || *mux != *s.multiplex_value)) continue;
    if (auto v = decode_signal(s, frame.data.data(), frame.len)) out[s.name] = *v;
  }
  return out;
}

CanFrame encode_message(const DbcMessage& message, const std::map<std::string, double>& values) {
  CanFrame frame;
  frame.id = message.id;
  frame.extended = message.extended;
  frame.len = static_cast<std::uint8_t>(message.size);
  frame.fd = message.fd || message.size > 8;
  for (const auto& [name, v] : values)
    if (!message.find_signal(name))
      throw std::invalid_argument("message " + message.name + " has no signal " + name);
  std::optional<std::uint64_t> mux;
  if (const DbcSignal* m = message.multiplexor()) {
    auto it = values.find(m->name);
    mux = physical_to_raw(*m, it == values.end() ? 0.0 : it->second) & field_mask(m->length);
  }
  for (const auto& s : message.signals) {
    if (s.multiplex_value && (!mux || *mux != *s.multiplex_value)) continue;
    auto it = values.find(s.name);
    insert_raw(s, it == values.end() ? 0 : physical_to_raw(s, it->second), frame.data.data());
  }
  return frame;
}

// ---- parser -------------------------------------------------------------------------------------
namespace {

struct ParseError {
  int line;
  std::string message;
};

// A ParseError and what it concerns, for the skip list of a tolerant load.
struct StatementError {
  ParseError error;
  std::string message;               // message name, when known
  std::vector<std::string> signals;  // signal names, when known
};

// Whether `c` is one of the characters of `set`. Unlike std::strchr, a NUL byte in the text is
// never "in" the set (strchr finds the terminator: a NUL in a receiver list looped forever, found
// by fuzz_dbc).
bool is_one_of(char c, const char* set) {
  return c != '\0' && std::strchr(set, c) != nullptr;
}

// A cursor over one statement's text.
class Cursor {
 public:
  Cursor(std::string_view text, int line) : s_(text), line_(line) {}

  [[noreturn]] void fail(const std::string& why) const { throw ParseError{line_, why}; }
  void skip_ws() {
    while (pos_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[pos_]))) ++pos_;
  }
  bool at_end() {
    skip_ws();
    return pos_ >= s_.size();
  }
  char peek() {
    skip_ws();
    return pos_ < s_.size() ? s_[pos_] : '\0';
  }
  bool accept(char c) {
    if (peek() == c) {
      ++pos_;
      return true;
    }
    return false;
  }
  void expect(char c, const char* what) {
    if (!accept(c)) fail(std::string("expected '") + c + "' " + what + near());
  }
  std::string identifier(const char* what) {
    skip_ws();
    std::size_t b = pos_;
    while (pos_ < s_.size() &&
           (std::isalnum(static_cast<unsigned char>(s_[pos_])) || s_[pos_] == '_'))
      ++pos_;
    if (b == pos_) fail(std::string("expected ") + what + near());
    return std::string(s_.substr(b, pos_ - b));
  }
  // A run of non-space characters other than the stop characters.
  std::string word(const char* stops = "") {
    skip_ws();
    std::size_t b = pos_;
    while (pos_ < s_.size() && !std::isspace(static_cast<unsigned char>(s_[pos_])) &&
           !is_one_of(s_[pos_], stops))
      ++pos_;
    return std::string(s_.substr(b, pos_ - b));
  }
  double number(const char* what) {
    skip_ws();
    std::size_t b = pos_;
    while (pos_ < s_.size() &&
           (std::isdigit(static_cast<unsigned char>(s_[pos_])) || is_one_of(s_[pos_], "+-.eE")))
      ++pos_;
    double v = 0;
    const char* first = s_.data() + b;
    const char* last = s_.data() + pos_;
    if (b < pos_ && *first == '+') ++first;
    auto r = std::from_chars(first, last, v);
    if (b == pos_ || r.ec != std::errc() || r.ptr != last)
      fail(std::string("expected a number for ") + what + near(b));
    return v;
  }
  std::uint64_t unsigned_integer(const char* what) {
    skip_ws();
    std::size_t b = pos_;
    while (pos_ < s_.size() && std::isdigit(static_cast<unsigned char>(s_[pos_]))) ++pos_;
    std::uint64_t v = 0;
    auto r = std::from_chars(s_.data() + b, s_.data() + pos_, v);
    if (b == pos_ || r.ec != std::errc())
      fail(std::string("expected an unsigned integer for ") + what + near(b));
    return v;
  }
  std::int64_t signed_integer(const char* what) {
    skip_ws();
    std::size_t b = pos_;
    if (pos_ < s_.size() && (s_[pos_] == '-' || s_[pos_] == '+')) ++pos_;
    while (pos_ < s_.size() && std::isdigit(static_cast<unsigned char>(s_[pos_]))) ++pos_;
    std::int64_t v = 0;
    const char* first = s_.data() + b;
    if (*first == '+') ++first;
    auto r = std::from_chars(first, s_.data() + pos_, v);
    if (r.ec != std::errc() || r.ptr != s_.data() + pos_)
      fail(std::string("expected an integer for ") + what + near(b));
    return v;
  }
  std::string quoted(const char* what) {
    skip_ws();
    if (pos_ >= s_.size() || s_[pos_] != '"')
      fail(std::string("expected a quoted ") + what + near());
    ++pos_;
    std::string out;
    while (pos_ < s_.size() && s_[pos_] != '"') {
      if (s_[pos_] == '\\' && pos_ + 1 < s_.size()) ++pos_;
      out += s_[pos_++];
    }
    if (pos_ >= s_.size()) fail(std::string("unterminated string in ") + what);
    ++pos_;
    return out;
  }

 private:
  std::string near(std::size_t at = std::string::npos) const {
    if (at == std::string::npos) at = pos_;
    if (at >= s_.size()) return " (at end of statement)";
    return " near '" + std::string(s_.substr(at, 20)) + "'";
  }
  std::string_view s_;
  std::size_t pos_ = 0;
  int line_;
};

bool is_terminated_keyword(std::string_view kw) {
  static const std::set<std::string_view> k{
      "CM_",          "VAL_",        "VAL_TABLE_",      "BA_DEF_",
      "BA_",          "BA_DEF_DEF_", "BA_DEF_SGTYPE_",  "BA_SGTYPE_",
      "SIG_VALTYPE_", "BO_TX_BU_",   "SIG_GROUP_",      "EV_",
      "ENVVAR_DATA_", "SGTYPE_",     "SGTYPE_VAL_",     "SIG_TYPE_REF_",
      "BA_DEF_REL_",  "BA_REL_",     "BA_DEF_DEF_REL_", "BU_SG_REL_",
      "BU_EV_REL_",   "BU_BO_REL_",  "SG_MUL_VAL_",     "CAT_DEF_",
      "CAT_",         "FILTER",      "SIG_GROUP_"};
  return k.count(kw) != 0;
}

// A keyword that starts a statement of its own: a multi-line statement cannot run into it.
bool starts_statement(std::string_view kw) {
  return is_terminated_keyword(kw) || kw == "BO_" || kw == "SG_" || kw == "BU_" || kw == "BS_" ||
         kw == "NS_" || kw == "VERSION";
}

bool looks_like_keyword(std::string_view w) {
  if (w.empty() || !std::isupper(static_cast<unsigned char>(w[0]))) return false;
  for (char c : w)
    if (!(std::isupper(static_cast<unsigned char>(c)) ||
          std::isdigit(static_cast<unsigned char>(c)) || c == '_'))
      return false;
  return true;
}

// VECTOR__INDEPENDENT_SIG_MSG, the pseudo message holding signals of no message: 0xC0000000 by
// the DBC convention; some tools write it without bit 31.
bool is_independent_signals_id(std::uint64_t raw_id) {
  return raw_id == 0xC0000000u || raw_id == 0x40000000u;
}

void parse_message(Cursor& c, DbcMessage& m, bool& skip) {
  const std::uint64_t raw_id = c.unsigned_integer("message id");
  m.name = c.identifier("message name");
  c.expect(':', "after the message name");
  const std::uint64_t size = c.unsigned_integer("message size");
  m.transmitter = c.word();
  skip = is_independent_signals_id(raw_id);
  if (skip) return;
  char hex[24];
  std::snprintf(hex, sizeof hex, " (0x%llX)", static_cast<unsigned long long>(raw_id));
  if (raw_id > 0xFFFFFFFFu) c.fail("message id " + std::to_string(raw_id) + hex + " too large");
  if ((raw_id & 0x60000000u) != 0)
    c.fail("message id " + std::to_string(raw_id) + hex +
           " has bit 29 or 30 set: not a CAN id (bit 31 marks a 29-bit id)");
  m.extended = (raw_id & 0x80000000u) != 0;
  m.id = static_cast<std::uint32_t>(raw_id & 0x1FFFFFFFu);
  if (!m.extended && m.id > kMaxStandardId)
    c.fail("standard (11-bit) message id " + std::to_string(raw_id) +
           " exceeds 2047 (set bit 31 for a 29-bit id)");
  if (size > 64 || (size > 8 && !is_valid_fd_length(static_cast<unsigned>(size))))
    c.fail("message size " + std::to_string(size) + " is not a CAN or CAN FD length");
  m.size = static_cast<unsigned>(size);
}

void parse_signal(Cursor& c, DbcSignal& s) {
  s.name = c.identifier("signal name");
  if (c.peek() != ':') {
    const std::string mux = c.word(":");
    if (mux == "M") {
      s.is_multiplexor = true;
    } else if (mux.size() >= 2 && mux[0] == 'm') {
      std::string digits = mux.substr(1);
      if (!digits.empty() && digits.back() == 'M') {  // extended multiplexing: mNM
        s.is_multiplexor = true;
        digits.pop_back();
      }
      std::uint64_t v = 0;
      auto r = std::from_chars(digits.data(), digits.data() + digits.size(), v);
      if (digits.empty() || r.ec != std::errc() || r.ptr != digits.data() + digits.size())
        c.fail("bad multiplex indicator '" + mux + "' (expected M or m<N>)");
      s.multiplex_value = v;
    } else {
      c.fail("bad multiplex indicator '" + mux + "' (expected M or m<N>)");
    }
  }
  c.expect(':', "after the signal name");
  const std::uint64_t start = c.unsigned_integer("start bit");
  c.expect('|', "between start bit and length");
  const std::uint64_t length = c.unsigned_integer("signal length");
  c.expect('@', "before the byte order");
  const std::uint64_t order = c.unsigned_integer("byte order (0 Motorola, 1 Intel)");
  if (order > 1) c.fail("byte order must be 0 (Motorola) or 1 (Intel)");
  if (c.accept('+')) {
    s.is_signed = false;
  } else if (c.accept('-')) {
    s.is_signed = true;
  } else {
    c.fail("expected '+' (unsigned) or '-' (signed) after the byte order");
  }
  c.expect('(', "before factor,offset");
  s.factor = c.number("factor");
  c.expect(',', "between factor and offset");
  s.offset = c.number("offset");
  c.expect(')', "after factor,offset");
  c.expect('[', "before min|max");
  s.minimum = c.number("minimum");
  c.expect('|', "between minimum and maximum");
  s.maximum = c.number("maximum");
  c.expect(']', "after min|max");
  s.unit = c.quoted("unit");
  while (!c.at_end()) {
    std::string r = c.word(",");
    if (!r.empty()) s.receivers.push_back(r);
    c.accept(',');
  }
  if (length < 1 || length > 64)
    c.fail("signal length " + std::to_string(length) + " not in 1..64");
  if (start > 511) c.fail("start bit " + std::to_string(start) + " beyond 64 bytes");
  if (s.factor == 0.0 || !std::isfinite(s.factor)) c.fail("factor must be finite and non-zero");
  s.start_bit = static_cast<unsigned>(start);
  s.length = static_cast<unsigned>(length);
  s.byte_order = order == 1 ? ByteOrder::kIntel : ByteOrder::kMotorola;
}

// Text lines of a DBC: a UTF-8 byte order mark dropped; LF, CR LF and CR alone end a line.
std::vector<std::string_view> split_lines(std::string_view text) {
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  std::vector<std::string_view> lines;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    std::size_t end = text.find_first_of("\r\n", pos);
    if (end == std::string_view::npos) end = text.size();
    lines.push_back(text.substr(pos, end - pos));
    pos = end + (end + 1 < text.size() && text[end] == '\r' && text[end + 1] == '\n' ? 2 : 1);
  }
  return lines;
}

// The n-th white-space separated word of `body` without a trailing ':' (a message or signal name
// for the skip list of a statement that did not parse).
std::string nth_word(std::string_view body, int n) {
  std::istringstream in{std::string(body.substr(0, 200))};
  std::string w;
  for (int i = 0; i <= n; ++i)
    if (!(in >> w)) return {};
  const std::size_t colon = w.find(':');
  return colon == std::string::npos ? w : w.substr(0, colon);
}

// The physical value of the raw extreme `raw` is finite.
bool finite_physical(const DbcSignal& s, double raw) {
  return std::isfinite(raw * s.factor + s.offset);
}

// Why the signal cannot be decoded correctly on its own (empty when it can).
std::string signal_problem(const DbcSignal& s, const DbcMessage& m) {
  if (s.byte_order == ByteOrder::kIntel
          ? s.start_bit + s.length > 8 * m.size
          : s.last_byte() >= m.size || motorola_msb_index(s.start_bit) + s.length > 8 * m.size)
    return "signal " + s.name + " (start " + std::to_string(s.start_bit) + ", length " +
           std::to_string(s.length) + ") does not fit in " + std::to_string(m.size) +
           " bytes of message " + m.name;
  if (s.has_range() && s.minimum > s.maximum)
    return "signal " + s.name + " has minimum " + std::to_string(s.minimum) + " > maximum " +
           std::to_string(s.maximum);
  double lo = 0.0, hi = 0.0;
  switch (s.value_type) {
    case SignalValueType::kFloat32:
      lo = -static_cast<double>(std::numeric_limits<float>::max());
      hi = -lo;
      break;
    case SignalValueType::kFloat64:  // any factor but 1 can overflow a double: checked as offset
      lo = hi = 0.0;
      break;
    case SignalValueType::kInteger:
      lo = s.is_signed ? -std::ldexp(1.0, static_cast<int>(s.length) - 1) : 0.0;
      hi = std::ldexp(1.0, static_cast<int>(s.length) - (s.is_signed ? 1 : 0));
      break;
  }
  if (!finite_physical(s, lo) || !finite_physical(s, hi))
    return "signal " + s.name + ": factor " + std::to_string(s.factor) + " and offset " +
           std::to_string(s.offset) + " overflow a double over the raw range";
  return {};
}

// Bits (DBC numbering, 0..511) a signal occupies.
std::vector<unsigned> signal_bits(const DbcSignal& s) {
  std::vector<unsigned> bits;
  if (s.byte_order == ByteOrder::kIntel) {
    for (unsigned b = 0; b < s.length; ++b) bits.push_back(s.start_bit + b);
  } else {
    const unsigned msb = motorola_msb_index(s.start_bit);
    for (unsigned q = msb; q < msb + s.length; ++q) bits.push_back((q / 8) * 8 + 7 - q % 8);
  }
  return bits;
}

// Finds, for each signal in order, an earlier signal it overlaps while both can be present (not
// in different multiplexed groups). Returns (later, earlier) index pairs.
std::vector<std::pair<std::size_t, std::size_t>> overlapping_signals(const DbcMessage& m) {
  constexpr int kFree = -1;
  std::vector<int> always(512, kFree);               // owner of each bit among unmultiplexed
  std::vector<int> any_group(512, kFree);            // some multiplexed owner of each bit
  std::map<std::uint64_t, std::vector<int>> groups;  // owners per multiplexor value
  std::vector<std::pair<std::size_t, std::size_t>> found;
  for (std::size_t i = 0; i < m.signals.size(); ++i) {
    const DbcSignal& s = m.signals[i];
    const auto bits = signal_bits(s);
    std::vector<int>* group = nullptr;
    if (s.multiplex_value) {
      auto& g = groups[*s.multiplex_value];
      if (g.empty()) g.assign(512, kFree);
      group = &g;
    }
    int clash = kFree;
    for (unsigned b : bits) {
      if (b >= 512) continue;
      if (always[b] != kFree)
        clash = always[b];
      else if (group && (*group)[b] != kFree)
        clash = (*group)[b];
      else if (!group && any_group[b] != kFree)
        clash = any_group[b];
      if (clash != kFree) break;
    }
    if (clash != kFree) {
      found.emplace_back(i, static_cast<std::size_t>(clash));
      continue;  // not entered: it will be skipped
    }
    for (unsigned b : bits) {
      if (b >= 512) continue;
      if (group) {
        (*group)[b] = static_cast<int>(i);
        any_group[b] = static_cast<int>(i);
      } else {
        always[b] = static_cast<int>(i);
      }
    }
  }
  return found;
}

// The parse of one DBC text. Strict: the first problem throws ParseError. Tolerant: problems are
// recorded in db.skipped and parsing goes on.
class DbcParser {
 public:
  DbcParser(std::string_view text, bool strict) : lines_(split_lines(text)), strict_(strict) {}

  DbcDatabase run() {
    for (i_ = 0; i_ < lines_.size(); ++i_) {
      std::string_view l = lines_[i_];
      const bool indented = !l.empty() && (l[0] == ' ' || l[0] == '\t');
      const std::size_t b = l.find_first_not_of(" \t");
      if (b == std::string_view::npos) continue;
      const std::string_view body = l.substr(b);
      if (body.substr(0, 2) == "//") continue;
      const std::string_view kw = body.substr(0, body.find_first_of(" \t:"));
      if (in_ns_) {
        if (indented && kw != "SG_" && kw != "BO_") continue;
        in_ns_ = false;
      }
      try {
        statement(kw, body);
      } catch (const StatementError& e) {
        if (strict_) throw e.error;
        skip(e, std::string(kw));
      } catch (const ParseError& e) {
        if (strict_) throw;
        skip(StatementError{e, guess_message(kw, body, indented), guess_signals(kw, body)},
             std::string(kw));
      }
    }
    apply_frame_formats();
    validate();
    return std::move(db_);
  }

 private:
  int line_no() const { return static_cast<int>(i_) + 1; }

  void statement(std::string_view kw, std::string_view body) {
    if (kw == "NS_") {
      in_ns_ = true;
      return;
    }
    if (kw == "VERSION" || kw == "BS_" || kw == "BU_" || kw == "NS_DESC_") return;
    if (kw == "BO_") {
      current_ = kNone;
      block_ = Block::kNone;
      Cursor c(body.substr(3), line_no());
      DbcMessage m;
      m.line = line_no();
      bool independent = false;
      parse_message(c, m, independent);
      if (independent) {
        block_ = Block::kIndependent;
        return;
      }
      db_.messages.push_back(std::move(m));
      current_ = db_.messages.size() - 1;
      block_ = Block::kMessage;
      return;
    }
    if (kw == "SG_") {
      if (block_ == Block::kNone) throw ParseError{line_no(), "SG_ outside a BO_ message"};
      if (block_ == Block::kSkipped) {  // the signals of a skipped message go with it
        db_.skipped[skipped_block_].signals.push_back(nth_word(body, 1));
        return;
      }
      Cursor c(body.substr(3), line_no());
      DbcSignal s;
      s.line = line_no();
      parse_signal(c, s);
      if (block_ == Block::kMessage) db_.messages[current_].signals.push_back(std::move(s));
      return;
    }
    if (is_terminated_keyword(kw)) {
      current_ = kNone;
      block_ = Block::kNone;
      const int first_line = line_no();
      const std::string stmt = gather_terminated(kw, body);
      Cursor c(stmt, first_line);
      terminated(kw, c);
      return;
    }
    if (looks_like_keyword(kw)) return;  // an unknown section: tolerated
    throw ParseError{line_no(), "unexpected text '" + std::string(body.substr(0, 30)) + "'"};
  }

  // The statement from line i_ up to its ';' outside quotes (CM_ strings may span lines); i_ is
  // left on its last line. A line starting another statement before the ';' is an error naming
  // the missing ';'.
  std::string gather_terminated(std::string_view kw, std::string_view body) {
    const std::size_t first = i_;
    std::string stmt;
    bool in_quote = false;
    std::string_view part = body.substr(kw.size());
    for (std::size_t j = first;;) {
      for (std::size_t k = 0; k < part.size(); ++k) {
        const char ch = part[k];
        stmt += ch;
        if (ch == '\\' && in_quote && k + 1 < part.size()) {
          stmt += part[++k];
          continue;
        }
        if (ch == '"') in_quote = !in_quote;
        if (ch == ';' && !in_quote) {
          i_ = j;
          return stmt;
        }
      }
      if (++j >= lines_.size()) {
        // An unterminated string: only its first line is known to belong to it.
        throw ParseError{static_cast<int>(first) + 1,
                         std::string(kw) + " statement not terminated by ';'" +
                             (in_quote ? " (unterminated string)" : "")};
      }
      const std::string_view next = lines_[j];
      const std::size_t b = next.find_first_not_of(" \t");
      if (!in_quote && b != std::string_view::npos) {
        const std::string_view next_kw = next.substr(b, next.find_first_of(" \t:", b) - b);
        if (starts_statement(next_kw)) {
          i_ = j - 1;  // resume at the statement that follows
          throw ParseError{static_cast<int>(first) + 1,
                           "missing ';' at the end of " + std::string(kw) + " (line " +
                               std::to_string(j + 1) + " starts the next statement)"};
        }
      }
      stmt += '\n';
      part = next;
    }
  }

  DbcMessage* find_mutable(std::uint64_t raw_id) {
    if (raw_id > 0xFFFFFFFFu || (raw_id & 0x60000000u) != 0) return nullptr;
    const bool ext = (raw_id & 0x80000000u) != 0;
    const auto id = static_cast<std::uint32_t>(raw_id & 0x1FFFFFFFu);
    for (auto& m : db_.messages)
      if (m.id == id && m.extended == ext) return &m;
    return nullptr;
  }

  void terminated(std::string_view kw, Cursor& c) {
    if (kw == "CM_") {
      comment(c);
    } else if (kw == "VAL_TABLE_") {
      const std::string name = c.identifier("value table name");
      auto table = value_list(c);
      c.expect(';', "at the end of VAL_TABLE_");
      db_.value_tables[name] = std::move(table);
    } else if (kw == "VAL_") {
      if (!std::isdigit(static_cast<unsigned char>(c.peek()))) return;  // environment variable
      const auto id = c.unsigned_integer("message id");
      const std::string sig = c.identifier("signal name");
      auto table = value_list(c);
      c.expect(';', "at the end of VAL_");
      if (auto* m = find_mutable(id))
        for (auto& s : m->signals)
          if (s.name == sig) s.value_descriptions = table;
    } else if (kw == "SIG_VALTYPE_") {
      value_type(c);
    } else if (kw == "BA_DEF_") {
      attribute_definition(c);
    } else if (kw == "BA_DEF_DEF_") {
      if (c.peek() != '"' || c.quoted("attribute name") != "VFrameFormat") return;
      if (c.peek() == '"') frame_format_default_ = c.quoted("VFrameFormat default");
    } else if (kw == "BA_") {
      attribute(c);
    }
    // Other terminated statements (attributes, groups, environment variables) are tolerated.
  }

  std::map<std::int64_t, std::string> value_list(Cursor& c) {
    std::map<std::int64_t, std::string> table;
    while (c.peek() != ';' && !c.at_end()) {
      const auto v = c.signed_integer("value");
      table[v] = c.quoted("value description");
    }
    return table;
  }

  void comment(Cursor& c) {
    if (c.peek() == '"') {
      db_.comment = c.quoted("comment");
    } else {
      const std::string what = c.identifier("comment object (BO_, SG_, BU_, EV_)");
      if (what == "BO_") {
        const auto id = c.unsigned_integer("message id");
        std::string text = c.quoted("comment");
        if (auto* m = find_mutable(id)) m->comment = text;
      } else if (what == "SG_") {
        const auto id = c.unsigned_integer("message id");
        const std::string sig = c.identifier("signal name");
        std::string text = c.quoted("comment");
        if (auto* m = find_mutable(id))
          for (auto& s : m->signals)
            if (s.name == sig) s.comment = text;
      } else if (what == "BU_" || what == "EV_") {
        c.identifier("name");
        c.quoted("comment");
      } else {
        c.fail("unknown comment object '" + what + "'");
      }
    }
    c.expect(';', "at the end of CM_");
  }

  // SIG_VALTYPE_ changes how a signal decodes: a broken one puts that signal in doubt.
  void value_type(Cursor& c) {
    const auto id = c.unsigned_integer("message id");
    DbcMessage* m = find_mutable(id);
    const std::string sig = c.identifier("signal name");
    try {
      c.accept(':');
      const auto type = c.unsigned_integer("value type (0 integer, 1 float, 2 double)");
      c.expect(';', "at the end of SIG_VALTYPE_");
      if (type > 2) c.fail("SIG_VALTYPE_ must be 0, 1 or 2");
      if (!m) return;
      for (auto& s : m->signals) {
        if (s.name != sig) continue;
        if ((type == 1 && s.length != 32) || (type == 2 && s.length != 64))
          c.fail("float signal " + sig + " must be 32 (float) or 64 (double) bits long");
        s.value_type = type == 1   ? SignalValueType::kFloat32
                       : type == 2 ? SignalValueType::kFloat64
                                   : SignalValueType::kInteger;
      }
    } catch (const ParseError& e) {
      throw StatementError{e, m ? m->name : std::string(), {sig}};
    }
  }

  // BA_DEF_ BO_ "VFrameFormat" ENUM "StandardCAN","ExtendedCAN",...,"StandardCAN_FD",...;
  void attribute_definition(Cursor& c) {
    if (c.peek() != '"') c.identifier("attribute object");
    if (c.quoted("attribute name") != "VFrameFormat") return;
    if (c.identifier("attribute type") != "ENUM") return;
    std::vector<std::string> names;
    while (c.peek() == '"') {
      names.push_back(c.quoted("VFrameFormat value"));
      c.accept(',');
    }
    c.expect(';', "at the end of BA_DEF_");
    frame_format_names_ = std::move(names);
  }

  // BA_ "VFrameFormat" BO_ <id> <enum index or "name">;
  void attribute(Cursor& c) {
    if (c.peek() != '"' || c.quoted("attribute name") != "VFrameFormat") return;
    if (c.identifier("attribute object") != "BO_") return;
    const auto id = c.unsigned_integer("message id");
    FrameFormat f;
    f.line = line_no();
    if (c.peek() == '"') {
      f.name = c.quoted("VFrameFormat value");
    } else {
      f.index = c.signed_integer("VFrameFormat value");
    }
    c.expect(';', "at the end of BA_");
    frame_formats_[id] = f;
  }

  // Vector's VFrameFormat enum when the file has no BA_DEF_ of it.
  static const std::vector<std::string>& standard_frame_format_names() {
    static const std::vector<std::string> names = {
        "StandardCAN", "ExtendedCAN", "reserved",       "reserved",      "reserved", "reserved",
        "reserved",    "reserved",    "reserved",       "reserved",      "reserved", "reserved",
        "reserved",    "reserved",    "StandardCAN_FD", "ExtendedCAN_FD"};
    return names;
  }
  static bool is_fd_format(const std::string& name) {
    return name.size() >= 3 && name.compare(name.size() - 3, 3, "_FD") == 0;
  }

  void apply_frame_formats() {
    const auto& names =
        frame_format_names_.empty() ? standard_frame_format_names() : frame_format_names_;
    const bool default_fd = is_fd_format(frame_format_default_);
    for (auto& m : db_.messages) m.fd = default_fd || m.size > 8;
    for (const auto& [raw_id, f] : frame_formats_) {
      DbcMessage* m = find_mutable(raw_id);
      if (!m) continue;
      std::string name = f.name;
      if (name.empty()) {
        if (f.index < 0 || static_cast<std::size_t>(f.index) >= names.size()) {
          const ParseError e{f.line, "VFrameFormat " + std::to_string(f.index) + " of message " +
                                         m->name + " is not a value of its BA_DEF_ enum"};
          if (strict_) throw e;
          skip(StatementError{e, m->name, {}}, "BA_");
          continue;
        }
        name = names[static_cast<std::size_t>(f.index)];
      }
      m->fd = is_fd_format(name) || m->size > 8;
    }
  }

  // Checks what the statements together must satisfy; tolerant: drops what fails, recording it.
  void validate() {
    std::set<std::pair<std::uint32_t, bool>> ids;
    std::map<std::string, int> lines;  // of each message name
    std::vector<DbcMessage> kept;
    kept.reserve(db_.messages.size());
    for (auto& m : db_.messages) {
      if (!ids.insert({m.id, m.extended}).second) {
        problem(m.line, "BO_", m.name, {},
                "duplicate message id " + std::to_string(m.id) + " (" + m.name + ")");
        continue;
      }
      // Messages are found by name (the mapping names them): two of one name would leave which
      // one decodes to the order of the file. Tolerant: skipped, and a mapping naming it refused.
      if (const auto [at, fresh] = lines.emplace(m.name, m.line); !fresh) {
        problem(m.line, "BO_", m.name, {},
                "duplicate message name " + m.name + " (first at line " +
                    std::to_string(at->second) + ")");
        continue;
      }
      validate_signals(m);
      kept.push_back(std::move(m));
    }
    db_.messages = std::move(kept);
  }

  void validate_signals(DbcMessage& m) {
    std::set<std::string> names;
    std::vector<bool> drop(m.signals.size(), false);
    for (std::size_t k = 0; k < m.signals.size(); ++k) {
      const DbcSignal& s = m.signals[k];
      std::string why;
      if (!names.insert(s.name).second)
        why = "duplicate signal " + s.name + " in message " + m.name;
      if (why.empty()) why = signal_problem(s, m);
      if (why.empty() && s.multiplex_value && !m.multiplexor())
        why = "multiplexed signal " + s.name + " but message " + m.name +
              " has no multiplexor (M) signal";
      if (!why.empty()) {
        problem(s.line, "SG_", m.name, {s.name}, why);
        drop[k] = true;
      }
    }
    erase_dropped(m, drop);
    int multiplexors = 0;
    for (const auto& s : m.signals) multiplexors += s.is_multiplexor ? 1 : 0;
    if (multiplexors > 1) {
      problem(m.line, "BO_", m.name, {},
              "message " + m.name + " has more than one multiplexor signal");
      m.signals.clear();  // tolerant: no signal of it can be trusted; the mapping check refuses it
      return;
    }
    drop.assign(m.signals.size(), false);
    for (const auto& [later, earlier] : overlapping_signals(m)) {
      const DbcSignal& s = m.signals[later];
      problem(s.line, "SG_", m.name, {s.name, m.signals[earlier].name},
              "signal " + s.name + " overlaps signal " + m.signals[earlier].name + " (line " +
                  std::to_string(m.signals[earlier].line) + ") in message " + m.name);
      drop[later] = true;
    }
    erase_dropped(m, drop);
  }

  static void erase_dropped(DbcMessage& m, const std::vector<bool>& drop) {
    std::vector<DbcSignal> kept;
    for (std::size_t k = 0; k < m.signals.size(); ++k)
      if (!drop[k]) kept.push_back(std::move(m.signals[k]));
    m.signals = std::move(kept);
  }

  void problem(int line, const char* keyword, const std::string& message,
               std::vector<std::string> signals, const std::string& why) {
    if (strict_) throw ParseError{line, why};
    db_.skipped.push_back({line, keyword, message, std::move(signals), why});
  }

  void skip(const StatementError& e, const std::string& keyword) {
    db_.skipped.push_back({e.error.line, keyword, e.message, e.signals, e.error.message});
    if (keyword == "BO_") {
      current_ = kNone;
      block_ = Block::kSkipped;
      skipped_block_ = db_.skipped.size() - 1;
    }
  }

  std::string guess_message(std::string_view kw, std::string_view body, bool indented) const {
    if (kw == "BO_") return nth_word(body, 2);
    if (kw == "SG_" || indented) {
      if (block_ == Block::kMessage) return db_.messages[current_].name;
      if (block_ == Block::kSkipped) return db_.skipped[skipped_block_].message;
    }
    return {};
  }
  static std::vector<std::string> guess_signals(std::string_view kw, std::string_view body) {
    if (kw != "SG_") return {};
    std::string name = nth_word(body, 1);
    if (name.empty()) return {};
    return {name};
  }

  enum class Block { kNone, kMessage, kIndependent, kSkipped };  // what SG_ lines belong to
  static constexpr std::size_t kNone = static_cast<std::size_t>(-1);
  struct FrameFormat {
    int line = 0;
    std::int64_t index = -1;
    std::string name;
  };

  std::vector<std::string_view> lines_;
  bool strict_;
  std::size_t i_ = 0;
  DbcDatabase db_;
  std::size_t current_ = kNone;
  Block block_ = Block::kNone;
  std::size_t skipped_block_ = 0;
  bool in_ns_ = false;
  std::vector<std::string> frame_format_names_;
  std::string frame_format_default_;
  std::map<std::uint64_t, FrameFormat> frame_formats_;
};

}  // namespace

std::string DbcDatabase::describe(const DbcSkippedStatement& s) const {
  std::string what = s.keyword.empty() ? "text" : s.keyword;
  if (s.keyword == "SG_" && !s.signals.empty()) what += " " + s.signals.front();
  if (!s.message.empty()) what += (s.keyword == "BO_" ? " " : " of message ") + s.message;
  if (s.keyword == "BO_" && !s.signals.empty())
    what += " with its " + std::to_string(s.signals.size()) + " signal(s)";
  return printable(source + ":" + std::to_string(s.line) + ": skipped " + what + ": " + s.reason);
}

std::vector<std::string> DbcDatabase::skipped_warnings(std::size_t max_listed) const {
  std::vector<std::string> out;
  for (std::size_t k = 0; k < skipped.size() && k < max_listed; ++k)
    out.push_back(describe(skipped[k]));
  if (!skipped.empty())
    out.push_back(source + ": " + std::to_string(skipped.size()) +
                  " malformed statement(s) skipped in all (--strict-dbc refuses the file instead)");
  return out;
}

DbcParseResult parse_dbc(std::string_view text, const std::string& source,
                         const DbcParseOptions& options) {
  try {
    DbcParser parser(text, options.strict);
    DbcDatabase database = parser.run();
    database.source = source;
    return database;
  } catch (const ParseError& e) {
    return Unexpected(printable(source + ":" + std::to_string(e.line) + ": " + e.message));
  }
}

DbcParseResult load_dbc(const std::string& path, const DbcParseOptions& options) {
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode))
    return Unexpected(path + ": is a folder, not a DBC file");
  // Bounded: `--dbc /dev/zero` grew by 250 MB/s until the kernel killed the process.
  const auto text = read_regular_file(path, kMaxDescriptionFileBytes);
  if (!text) return Unexpected("DBC file " + text.error());
  return parse_dbc(*text, path, options);
}

}  // namespace ecompass::transport
