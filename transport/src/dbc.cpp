#include "ecompass/transport/dbc.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>

namespace ecompass::transport {

// ---- bit layout ---------------------------------------------------------------------------------
namespace {

// Big-endian linear index of a Motorola signal's most significant bit: index q is bit 7 - q % 8 of
// byte q / 8, so consecutive indices walk the frame in network order.
unsigned motorola_msb_index(unsigned start_bit) { return (start_bit / 8) * 8 + (7 - start_bit % 8); }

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

std::optional<double> decode_signal(const DbcSignal& s, const std::uint8_t* data, std::size_t size) {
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
  frame.fd = message.size > 8;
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
           !std::strchr(stops, s_[pos_]))
      ++pos_;
    return std::string(s_.substr(b, pos_ - b));
  }
  double number(const char* what) {
    skip_ws();
    std::size_t b = pos_;
    while (pos_ < s_.size() && (std::isdigit(static_cast<unsigned char>(s_[pos_])) ||
                                std::strchr("+-.eE", s_[pos_])))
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
    if (pos_ >= s_.size() || s_[pos_] != '"') fail(std::string("expected a quoted ") + what + near());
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
      "CM_",         "VAL_",        "VAL_TABLE_",     "BA_DEF_",      "BA_",
      "BA_DEF_DEF_", "BA_DEF_SGTYPE_", "BA_SGTYPE_",  "SIG_VALTYPE_", "BO_TX_BU_",
      "SIG_GROUP_",  "EV_",         "ENVVAR_DATA_",   "SGTYPE_",      "SGTYPE_VAL_",
      "SIG_TYPE_REF_", "BA_DEF_REL_", "BA_REL_",      "BA_DEF_DEF_REL_", "BU_SG_REL_",
      "BU_EV_REL_",  "BU_BO_REL_",  "SG_MUL_VAL_",    "CAT_DEF_",     "CAT_",
      "FILTER",      "SIG_GROUP_"};
  return k.count(kw) != 0;
}

bool looks_like_keyword(std::string_view w) {
  if (w.empty() || !std::isupper(static_cast<unsigned char>(w[0]))) return false;
  for (char c : w)
    if (!(std::isupper(static_cast<unsigned char>(c)) || std::isdigit(static_cast<unsigned char>(c)) ||
          c == '_'))
      return false;
  return true;
}

constexpr std::uint64_t kIndependentSignalsId = 0xC0000000u;  // VECTOR__INDEPENDENT_SIG_MSG

void parse_message(Cursor& c, DbcMessage& m, bool& skip) {
  const std::uint64_t raw_id = c.unsigned_integer("message id");
  m.name = c.identifier("message name");
  c.expect(':', "after the message name");
  const std::uint64_t size = c.unsigned_integer("message size");
  m.transmitter = c.word();
  skip = raw_id == kIndependentSignalsId;
  if (skip) return;
  if (raw_id > 0xFFFFFFFFu) c.fail("message id " + std::to_string(raw_id) + " too large");
  m.extended = (raw_id & 0x80000000u) != 0;
  m.id = static_cast<std::uint32_t>(raw_id & 0x1FFFFFFFu);
  if (!m.extended && m.id > kMaxStandardId)
    c.fail("standard (11-bit) message id " + std::to_string(raw_id) +
           " exceeds 2047 (set bit 31 for a 29-bit id)");
  if ((raw_id & 0x60000000u) != 0 && m.extended)
    c.fail("message id " + std::to_string(raw_id) + " has bits 29-30 set");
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
  if (length < 1 || length > 64) c.fail("signal length " + std::to_string(length) + " not in 1..64");
  if (start > 511) c.fail("start bit " + std::to_string(start) + " beyond 64 bytes");
  if (s.factor == 0.0 || !std::isfinite(s.factor)) c.fail("factor must be finite and non-zero");
  s.start_bit = static_cast<unsigned>(start);
  s.length = static_cast<unsigned>(length);
  s.byte_order = order == 1 ? ByteOrder::kIntel : ByteOrder::kMotorola;
}

DbcMessage* find_mutable(DbcDatabase& db, std::uint64_t raw_id) {
  const bool ext = (raw_id & 0x80000000u) != 0;
  const auto id = static_cast<std::uint32_t>(raw_id & 0x1FFFFFFFu);
  for (auto& m : db.messages)
    if (m.id == id && m.extended == ext) return &m;
  return nullptr;
}

void parse_terminated(std::string_view kw, Cursor& c, DbcDatabase& db) {
  if (kw == "CM_") {
    if (c.peek() == '"') {
      db.comment = c.quoted("comment");
    } else {
      const std::string what = c.identifier("comment object (BO_, SG_, BU_, EV_)");
      if (what == "BO_") {
        const auto id = c.unsigned_integer("message id");
        std::string text = c.quoted("comment");
        if (auto* m = find_mutable(db, id)) m->comment = text;
      } else if (what == "SG_") {
        const auto id = c.unsigned_integer("message id");
        const std::string sig = c.identifier("signal name");
        std::string text = c.quoted("comment");
        if (auto* m = find_mutable(db, id))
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
  } else if (kw == "VAL_TABLE_") {
    const std::string name = c.identifier("value table name");
    auto& table = db.value_tables[name];
    while (c.peek() != ';' && !c.at_end()) {
      const auto v = c.signed_integer("value");
      table[v] = c.quoted("value description");
    }
    c.expect(';', "at the end of VAL_TABLE_");
  } else if (kw == "VAL_") {
    if (!std::isdigit(static_cast<unsigned char>(c.peek()))) return;  // environment variable
    const auto id = c.unsigned_integer("message id");
    const std::string sig = c.identifier("signal name");
    std::map<std::int64_t, std::string> table;
    while (c.peek() != ';' && !c.at_end()) {
      const auto v = c.signed_integer("value");
      table[v] = c.quoted("value description");
    }
    c.expect(';', "at the end of VAL_");
    if (auto* m = find_mutable(db, id))
      for (auto& s : m->signals)
        if (s.name == sig) s.value_descriptions = table;
  } else if (kw == "SIG_VALTYPE_") {
    const auto id = c.unsigned_integer("message id");
    const std::string sig = c.identifier("signal name");
    c.accept(':');
    const auto type = c.unsigned_integer("value type (0 integer, 1 float, 2 double)");
    c.expect(';', "at the end of SIG_VALTYPE_");
    if (type > 2) c.fail("SIG_VALTYPE_ must be 0, 1 or 2");
    if (auto* m = find_mutable(db, id)) {
      for (auto& s : m->signals) {
        if (s.name != sig) continue;
        if ((type == 1 && s.length != 32) || (type == 2 && s.length != 64))
          c.fail("float signal " + sig + " must be 32 (float) or 64 (double) bits long");
        s.value_type = type == 1   ? SignalValueType::kFloat32
                       : type == 2 ? SignalValueType::kFloat64
                                   : SignalValueType::kInteger;
      }
    }
  }
  // Other terminated statements (attributes, groups, environment variables) are tolerated.
}

void validate(const DbcDatabase& db) {
  std::set<std::pair<std::uint32_t, bool>> ids;
  for (const auto& m : db.messages) {
    if (!ids.insert({m.id, m.extended}).second)
      throw ParseError{m.line, "duplicate message id " + std::to_string(m.id) + " (" + m.name + ")"};
    std::set<std::string> names;
    int multiplexors = 0;
    for (const auto& s : m.signals) {
      if (!names.insert(s.name).second)
        throw ParseError{s.line, "duplicate signal " + s.name + " in message " + m.name};
      if (s.byte_order == ByteOrder::kIntel ? s.start_bit + s.length > 8 * m.size
                                            : s.last_byte() >= m.size ||
                                                  motorola_msb_index(s.start_bit) + s.length > 8 * m.size)
        throw ParseError{s.line, "signal " + s.name + " (start " + std::to_string(s.start_bit) +
                                     ", length " + std::to_string(s.length) + ") does not fit in " +
                                     std::to_string(m.size) + " bytes of message " + m.name};
      if (s.is_multiplexor) ++multiplexors;
    }
    for (const auto& s : m.signals)
      if (s.multiplex_value && multiplexors == 0)
        throw ParseError{s.line, "multiplexed signal " + s.name + " but message " + m.name +
                                     " has no multiplexor (M) signal"};
    if (multiplexors > 1)
      throw ParseError{m.line, "message " + m.name + " has more than one multiplexor signal"};
  }
}

}  // namespace

DbcParseResult parse_dbc(std::string_view text, const std::string& source) {
  DbcParseResult result;
  DbcDatabase db;
  // Split into lines, keeping 1-based numbers.
  std::vector<std::string_view> lines;
  for (std::size_t pos = 0; pos <= text.size();) {
    std::size_t nl = text.find('\n', pos);
    if (nl == std::string_view::npos) nl = text.size();
    std::string_view l = text.substr(pos, nl - pos);
    if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
    lines.push_back(l);
    pos = nl + 1;
  }
  try {
    DbcMessage* current = nullptr;  // message receiving SG_ lines
    bool skipping_message = false;  // inside VECTOR__INDEPENDENT_SIG_MSG
    bool in_ns = false;
    for (std::size_t i = 0; i < lines.size(); ++i) {
      const int line_no = static_cast<int>(i) + 1;
      std::string_view l = lines[i];
      const bool indented = !l.empty() && (l[0] == ' ' || l[0] == '\t');
      std::size_t b = l.find_first_not_of(" \t");
      if (b == std::string_view::npos) continue;
      std::string_view body = l.substr(b);
      if (body.substr(0, 2) == "//") continue;
      std::size_t e = body.find_first_of(" \t:");
      std::string_view kw = body.substr(0, e);
      if (in_ns) {
        if (indented && kw != "SG_" && kw != "BO_") continue;
        in_ns = false;
      }
      if (kw == "NS_") {
        in_ns = true;
        continue;
      }
      if (kw == "VERSION" || kw == "BS_" || kw == "BU_" || kw == "NS_DESC_") continue;
      if (kw == "BO_") {
        Cursor c(body.substr(3), line_no);
        DbcMessage m;
        m.line = line_no;
        bool skip = false;
        parse_message(c, m, skip);
        skipping_message = skip;
        if (skip) {
          current = nullptr;
        } else {
          db.messages.push_back(std::move(m));
          current = &db.messages.back();
        }
        continue;
      }
      if (kw == "SG_") {
        if (!current && !skipping_message) throw ParseError{line_no, "SG_ outside a BO_ message"};
        Cursor c(body.substr(3), line_no);
        DbcSignal s;
        s.line = line_no;
        parse_signal(c, s);
        if (current) current->signals.push_back(std::move(s));
        continue;
      }
      if (is_terminated_keyword(kw)) {
        current = nullptr;
        skipping_message = false;
        // Gather the statement up to a ';' outside quotes (CM_ strings may span lines).
        std::string stmt;
        bool in_quote = false, done = false;
        std::size_t j = i;
        std::string_view part = body.substr(kw.size());
        while (true) {
          for (std::size_t k = 0; k < part.size(); ++k) {
            const char ch = part[k];
            stmt += ch;
            if (ch == '\\' && in_quote && k + 1 < part.size()) {
              stmt += part[++k];
              continue;
            }
            if (ch == '"') in_quote = !in_quote;
            if (ch == ';' && !in_quote) {
              done = true;
              break;
            }
          }
          if (done) break;
          if (++j >= lines.size())
            throw ParseError{line_no, std::string(kw) + " statement not terminated by ';'" +
                                          (in_quote ? " (unterminated string)" : "")};
          stmt += '\n';
          part = lines[j];
        }
        Cursor c(stmt, line_no);
        parse_terminated(kw, c, db);
        i = j;
        continue;
      }
      if (looks_like_keyword(kw)) continue;  // an unknown section: tolerated
      throw ParseError{line_no, "unexpected text '" + std::string(body.substr(0, 30)) + "'"};
    }
    validate(db);
  } catch (const ParseError& e) {
    result.error = source + ":" + std::to_string(e.line) + ": " + e.message;
    return result;
  }
  result.database = std::move(db);
  return result;
}

DbcParseResult load_dbc(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    DbcParseResult r;
    r.error = path + ": cannot open DBC file";
    return r;
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_dbc(ss.str(), path);
}

}  // namespace ecompass::transport
