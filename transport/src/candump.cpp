#include "ecompass/transport/candump.hpp"

#include <sys/stat.h>

#include <charconv>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <tuple>
#include <utility>

#include "ecompass/printable.hpp"

namespace ecompass::transport {
namespace {

constexpr std::uint32_t kErrFlag = 0x20000000u;  // CAN_ERR_FLAG
constexpr std::uint32_t kErrMask = 0x1FFFFFFFu;

// "sec.nnnnnnnnn" of a valid stamp.
std::string format_stamp(std::int64_t stamp_ns) {
  char text[32];
  std::snprintf(text, sizeof text, "%lld.%09lld", static_cast<long long>(stamp_ns / 1'000'000'000),
                static_cast<long long>(stamp_ns % 1'000'000'000));
  return text;
}

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// Reads hex byte pairs (optionally '.'-separated) into data; returns the count.
Expected<std::size_t> parse_data(std::string_view s, std::uint8_t* data, std::size_t max) {
  std::size_t n = 0;
  std::size_t i = 0;
  while (i < s.size()) {
    if (s[i] == '.') {
      ++i;
      continue;
    }
    if (s[i] == '_') break;  // len8_dlc suffix, handled by the caller
    if (i + 1 >= s.size() || hex_value(s[i]) < 0 || hex_value(s[i + 1]) < 0) {
      return Unexpected("data must be pairs of hex digits");
    }
    if (n >= max) {
      return Unexpected("more than " + std::to_string(max) + " data bytes");
    }
    data[n++] = static_cast<std::uint8_t>(hex_value(s[i]) * 16 + hex_value(s[i + 1]));
    i += 2;
  }
  return n;
}

// "<seconds>.<fraction>" -> ns, exactly (integer arithmetic only; the range check comes before
// the multiplication, so nothing can overflow).
constexpr std::string_view kOutOfRange = " out of range (0 to ";

Expected<std::int64_t> parse_stamp(std::string_view stamp) {
  const std::size_t dot = stamp.find('.');
  if (dot == std::string_view::npos || dot == 0 || dot + 1 >= stamp.size())
    return Unexpected("timestamp '" + std::string(stamp.substr(0, 40)) +
                      "' must be <seconds>.<fraction>");
  const std::string_view sec_text = stamp.substr(0, dot);
  const std::string_view frac = stamp.substr(dot + 1);
  auto digits_only = [](std::string_view t) {
    for (char c : t)
      if (c < '0' || c > '9') return false;
    return true;
  };
  if (!digits_only(frac))
    return Unexpected("timestamp fraction '" + std::string(frac.substr(0, 40)) +
                      "' is not a number");
  if (frac.size() > 9) return Unexpected("timestamp fraction has more than 9 digits");
  const std::string out_of_range = "timestamp " + std::string(stamp.substr(0, 40)) +
                                   std::string(kOutOfRange) + std::to_string(kLatestStampSeconds) +
                                   " s, 1970-01-01 to 2100-01-01)";
  if (sec_text[0] == '-') return Unexpected(out_of_range);
  if (!digits_only(sec_text))
    return Unexpected("timestamp seconds '" + std::string(sec_text.substr(0, 40)) +
                      "' are not a number");
  std::uint64_t sec = 0;
  const auto r = std::from_chars(sec_text.data(), sec_text.data() + sec_text.size(), sec);
  if (r.ec == std::errc::result_out_of_range) return Unexpected(out_of_range);
  std::int64_t frac_ns = 0;
  for (std::size_t i = 0; i < 9; ++i)
    frac_ns = frac_ns * 10 + (i < frac.size() ? frac[i] - '0' : 0);
  if (sec > static_cast<std::uint64_t>(kLatestStampSeconds) ||
      (sec == static_cast<std::uint64_t>(kLatestStampSeconds) && frac_ns > 0))
    return Unexpected(out_of_range);
  return static_cast<std::int64_t>(sec) * 1'000'000'000 + frac_ns;
}

// Whether `line` is a record whose "(stamp)" is a number outside the range (not a malformed one).
bool stamp_out_of_range(std::string_view line) {
  const std::size_t open = line.find('(');
  const std::size_t close = line.find(')', open == std::string_view::npos ? 0 : open);
  if (open == std::string_view::npos || close == std::string_view::npos) return false;
  const auto stamp = parse_stamp(line.substr(open + 1, close - open - 1));
  return !stamp && stamp.error().find(kOutOfRange) != std::string::npos;
}

}  // namespace

std::string candump_interface_error(std::string_view name) {
  if (name.empty()) return "an empty interface name cannot be written in a candump log";
  if (name.size() > 15)
    return "interface name '" + std::string(name) + "' is longer than 15 bytes (Linux IFNAMSIZ)";
  for (char c : name) {
    const auto u = static_cast<unsigned char>(c);
    if (u <= 0x20 || u == 0x7F || c == '#' || c == '(' || c == ')')
      return "interface name '" + std::string(name) +
             "' holds white space, a control character, '#', '(' or ')': a candump log line "
             "written with it would not read back";
  }
  return {};
}

Expected<CanFrame> parse_candump_frame(std::string_view text) {
  CanFrame frame;
  const std::size_t hash = text.find('#');
  if (hash == std::string_view::npos) return Unexpected("no '#' between id and data");
  const std::string_view id_text = text.substr(0, hash);
  std::uint32_t id = 0;
  for (char c : id_text)
    if (hex_value(c) < 0) return Unexpected("id '" + std::string(id_text) + "' is not hexadecimal");
  if (id_text.size() == 3) {
    std::from_chars(id_text.data(), id_text.data() + 3, id, 16);
    if (id > 0x7FFu) return Unexpected("11-bit id " + std::string(id_text) + " exceeds 7FF");
    frame.id = id;
  } else if (id_text.size() == 8) {
    std::from_chars(id_text.data(), id_text.data() + 8, id, 16);
    if (id & kErrFlag) {
      frame.error = true;
      frame.id = id & kErrMask;
    } else if (id > 0x1FFFFFFFu) {
      return Unexpected("29-bit id " + std::string(id_text) + " exceeds 1FFFFFFF");
    } else {
      frame.extended = true;
      frame.id = id;
    }
  } else {
    return Unexpected("id must have 3 (11-bit) or 8 (29-bit) hex digits, got '" +
                      std::string(id_text) + "'");
  }
  std::string_view rest = text.substr(hash + 1);
  if (!rest.empty() && rest[0] == '#') {  // CAN FD
    if (frame.error) return Unexpected("an error frame cannot be CAN FD");
    if (rest.size() < 2 || hex_value(rest[1]) < 0)
      return Unexpected("CAN FD frame needs a flags digit after ##");
    const int flags = hex_value(rest[1]);
    frame.fd = true;
    frame.brs = (flags & 1) != 0;
    frame.esi = (flags & 2) != 0;
    const auto data = parse_data(rest.substr(2), frame.data.data(), kMaxFdData);
    if (!data) return Unexpected(data.error());
    const std::size_t n = *data;
    if (!is_valid_fd_length(static_cast<unsigned>(n)))
      return Unexpected("CAN FD length " + std::to_string(n) +
                        " is not 0-8, 12, 16, 20, 24, 32, 48 or 64");
    if (rest.find('_') != std::string_view::npos)
      return Unexpected("a CAN FD frame has no DLC suffix");
    frame.len = static_cast<std::uint8_t>(n);
    return frame;
  }
  if (!rest.empty() && (rest[0] == 'R' || rest[0] == 'r')) {
    if (frame.error) return Unexpected("an error frame cannot be a remote frame");
    frame.remote = true;
    std::string_view len = rest.substr(1);
    if (!len.empty() && len[0] != '_') {
      if (len.size() > 1 && len[1] != '_')
        return Unexpected("remote frame length must be one digit 0-8");
      if (len[0] < '0' || len[0] > '8') return Unexpected("remote frame length must be 0-8");
      frame.len = static_cast<std::uint8_t>(len[0] - '0');
    }
    return frame;
  }
  const auto data = parse_data(rest, frame.data.data(), kMaxClassicData);
  if (!data) return Unexpected(data.error());
  const std::size_t n = *data;
  frame.len = static_cast<std::uint8_t>(n);
  const std::size_t us = rest.find('_');
  if (us != std::string_view::npos) {
    const std::string_view dlc = rest.substr(us + 1);
    if (n != 8 || dlc.size() != 1 || hex_value(dlc[0]) < 9)
      return Unexpected("DLC suffix _9.._F is only valid after 8 data bytes");
  }
  return frame;
}

Expected<CandumpRecord> parse_candump_line(std::string_view line) {
  CandumpRecord record;
  auto skip_ws = [&](std::size_t p) {
    while (p < line.size() && (line[p] == ' ' || line[p] == '\t')) ++p;
    return p;
  };
  std::size_t p = skip_ws(0);
  if (p >= line.size()) return Unexpected("empty line");
  if (line[p] != '(') return Unexpected("expected '(' and a timestamp at the start");
  const std::size_t close = line.find(')', p);
  if (close == std::string_view::npos) return Unexpected("timestamp not closed by ')'");
  const std::string_view stamp = line.substr(p + 1, close - p - 1);
  const auto stamp_ns = parse_stamp(stamp);
  if (!stamp_ns) return Unexpected(stamp_ns.error());
  p = skip_ws(close + 1);
  std::size_t e = line.find_first_of(" \t", p);
  if (e == std::string_view::npos || e == p)
    return Unexpected("expected an interface name and a frame");
  record.interface = std::string(line.substr(p, e - p));
  p = skip_ws(e);
  e = line.find_first_of(" \t\r", p);
  if (e == std::string_view::npos) e = line.size();
  if (p >= line.size()) return Unexpected("missing frame after interface");
  auto frame = parse_candump_frame(line.substr(p, e - p));
  if (!frame) return Unexpected(frame.error());
  record.frame = *frame;
  record.frame.stamp_ns = *stamp_ns;
  return record;
}

std::string format_candump_frame(const CanFrame& f) {
  static const char* hex = "0123456789ABCDEF";
  std::string out;
  out.reserve(24 + 2 * f.len);
  char id[16];
  if (f.error) {
    std::snprintf(id, sizeof id, "%08X", (f.id & kErrMask) | kErrFlag);
  } else if (f.extended) {
    std::snprintf(id, sizeof id, "%08X", f.id & 0x1FFFFFFFu);
  } else {
    std::snprintf(id, sizeof id, "%03X", f.id & 0x7FFu);
  }
  out += id;
  out += '#';
  if (f.remote && !f.fd) {
    out += 'R';
    if (f.len > 0) out += static_cast<char>('0' + (f.len > 8 ? 8 : f.len));
    return out;
  }
  const std::size_t n = f.fd ? (f.len > 64 ? 64 : f.len) : (f.len > 8 ? 8 : f.len);
  if (f.fd) {
    out += '#';
    out += hex[(f.brs ? 1 : 0) | (f.esi ? 2 : 0)];
  }
  for (std::size_t i = 0; i < n; ++i) {
    out += hex[f.data[i] >> 4];
    out += hex[f.data[i] & 0xF];
  }
  return out;
}

std::string format_candump_line(const CanFrame& f, std::string_view interface) {
  const std::int64_t sec = f.stamp_ns / 1'000'000'000;
  const std::int64_t usec = (f.stamp_ns % 1'000'000'000) / 1000;
  char head[48];
  std::snprintf(head, sizeof head, "(%lld.%06lld) ", static_cast<long long>(sec),
                static_cast<long long>(usec));
  std::string out = head;
  out += interface;
  out += ' ';
  out += format_candump_frame(f);
  return out;
}

CandumpReader::CandumpReader(const std::string& path) : source_(path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) {
    open_error_ = path + ": is a folder, not a candump log";
    return;
  }
  file_ = std::make_unique<std::ifstream>(path, std::ios::binary);
  if (*file_) {
    in_ = file_.get();
  } else {
    open_error_ = path + ": cannot open candump log";
    file_.reset();
  }
}

CandumpReader::CandumpReader(std::istream& in, std::string source)
    : in_(&in), source_(std::move(source)) {}

CandumpReader::LineStatus CandumpReader::read_line() {
  buffer_.clear();
  std::streambuf* sb = in_->rdbuf();
  for (;;) {
    const int c = sb->sbumpc();
    if (c == std::char_traits<char>::eof())
      return buffer_.empty() ? LineStatus::kEnd : LineStatus::kLine;
    if (c == '\n') return LineStatus::kLine;
    if (buffer_.size() >= kMaxLineBytes) return LineStatus::kTooLong;
    buffer_.push_back(static_cast<char>(c));
  }
}

bool same_stream(const CandumpRecord& a, const CandumpRecord& b) {
  return a.frame.id == b.frame.id && a.frame.extended == b.frame.extended &&
         a.frame.error == b.frame.error && a.interface == b.interface;
}

std::uint64_t CandumpReader::stream_key(const CandumpRecord& record) {
  if (record.interface != last_interface_ || interfaces_.empty()) {
    const auto [it, added] =
        interfaces_.emplace(record.interface, static_cast<std::uint32_t>(interfaces_.size()));
    last_interface_ = record.interface;
    last_interface_index_ = it->second;
  }
  const CanFrame& f = record.frame;
  return (std::uint64_t{last_interface_index_} << 32) | (f.extended ? 0x80000000u : 0u) |
         (f.error ? 0x40000000u : 0u) | f.id;
}

namespace {
// "can0 110": a stream as candump writes it.
std::string stream_name(const std::string& interface, const CanFrame& f) {
  return interface + " " + format_candump_frame(f).substr(0, f.extended || f.error ? 8 : 3);
}
}  // namespace

bool CandumpReader::stamp_increases(const CandumpRecord& record) {
  const CanFrame& f = record.frame;
  const auto [it, added] = last_of_stream_.try_emplace(stream_key(record));
  StreamLast& s = it->second;
  if (added) {
    s = StreamLast{f.stamp_ns, line_, {}, 1, 0, record.interface, f};
    return true;
  }
  if (f.stamp_ns > s.stamp_ns) {
    s.before = std::make_pair(s.stamp_ns, s.line);
    s.stamp_ns = f.stamp_ns;
    s.line = line_;
    ++s.kept;
    return true;
  }
  ++s.dropped;
  if (time_not_increasing_++ == 0) {
    first_time_not_increasing_ = CandumpLineError{
        line_, "stamp " + format_stamp(f.stamp_ns) + " of " + stream_name(s.interface, f) +
                   " is not after " + format_stamp(s.stamp_ns) + " of line " +
                   std::to_string(s.line) + ": record dropped (time_not_increasing)"};
  }
  return false;
}

void CandumpReader::take_back(const CandumpRecord& record) {
  const auto it = last_of_stream_.find(stream_key(record));
  if (it == last_of_stream_.end() || it->second.stamp_ns != record.frame.stamp_ns) return;
  StreamLast& s = it->second;
  --s.kept;
  if (!s.before) {  // the stream's first record: the next one starts it afresh
    s.stamp_ns = std::numeric_limits<std::int64_t>::min();
    return;
  }
  std::tie(s.stamp_ns, s.line) = *s.before;
  s.before.reset();
}

std::string CandumpReader::time_order_error(const StreamFilter& counts) const {
  const StreamLast* worst = nullptr;
  for (const auto& [key, s] : last_of_stream_)
    if (s.dropped > s.kept && (!worst || s.dropped > worst->dropped) &&
        counts(s.interface, s.frame))
      worst = &s;
  if (!worst) return {};
  return source_ + ": " + stream_name(worst->interface, worst->frame) + ": " +
         std::to_string(worst->dropped) + " of " + std::to_string(worst->dropped + worst->kept) +
         " records dropped as not after the stream's last stamp (time_not_increasing): its "
         "time is broken (out of order, or a frame stamped far ahead, last kept at line " +
         std::to_string(worst->line) + "); what is left of it is not the recording";
}

bool CandumpReader::next(CandumpRecord& record) {
  CandumpReadStatus s;
  do {
    s = read(record, 1u << 20);
  } while (s == CandumpReadStatus::kBudget);
  return s == CandumpReadStatus::kRecord;
}

CandumpReadStatus CandumpReader::read(CandumpRecord& record, std::size_t max_lines) {
  const std::size_t start = line_;
  for (;;) {
    const std::size_t used = line_ - start;
    if (used >= max_lines) return CandumpReadStatus::kBudget;
    const auto st = read_unchecked(record, max_lines - used);
    if (st != CandumpReadStatus::kRecord || admit(record)) return st;
  }
}

bool CandumpReader::admit(const CandumpRecord& record) {
  if (!stamp_increases(record)) return false;
  ++records_;
  return true;
}

CandumpReadStatus CandumpReader::read_unchecked(CandumpRecord& record, std::size_t max_lines) {
  if (!in_ || !fatal_error_.empty()) return CandumpReadStatus::kEnd;
  for (std::size_t n = 0; n < max_lines; ++n) {
    const LineStatus ls = read_line();
    if (ls == LineStatus::kEnd) return CandumpReadStatus::kEnd;
    ++line_;
    if (ls == LineStatus::kTooLong) {
      fatal_error_ = source_ + ":" + std::to_string(line_) + ": line longer than " +
                     std::to_string(kMaxLineBytes) + " bytes: not a candump log; reading stopped";
      return CandumpReadStatus::kEnd;
    }
    std::string_view l = buffer_;
    if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
    const std::size_t b = l.find_first_not_of(" \t");
    if (b == std::string_view::npos || l[b] == '#' || l.substr(b, 2) == "//") continue;
    auto parsed = parse_candump_line(l);
    if (parsed) {
      record = std::move(*parsed);
      return CandumpReadStatus::kRecord;
    }
    // A well-formed stamp outside the time rules' range is the file's error, not one malformed
    // line to skip (README "Time rules": fatal for a file).
    if (stamp_out_of_range(l)) {
      fatal_error_ =
          source_ + ":" + std::to_string(line_) + ": " + parsed.error() + ": reading stopped";
      return CandumpReadStatus::kEnd;
    }
    ++malformed_;
    if (errors_.size() < kMaxKeptErrors) errors_.push_back({line_, parsed.error()});
  }
  return CandumpReadStatus::kBudget;
}

std::string CandumpReader::format_error(const CandumpLineError& e) const {
  return printable(source_ + ":" + std::to_string(e.line) + ": " + e.message);
}

void CandumpWriter::write(const CanFrame& frame, std::string_view interface) {
  if (std::string e = candump_interface_error(interface); !e.empty())
    throw std::invalid_argument(e);
  if (!is_valid_stamp(frame.stamp_ns))
    throw std::invalid_argument("stamp " + std::to_string(frame.stamp_ns) +
                                " ns is outside 1970-01-01 .. 2100-01-01: not written to the log");
  *out_ << format_candump_line(frame, interface) << '\n';
}

}  // namespace ecompass::transport
