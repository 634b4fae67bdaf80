#include "ecompass/transport/candump.hpp"

#include <charconv>
#include <cstdio>
#include <thread>

namespace ecompass::transport {
namespace {

constexpr std::uint32_t kErrFlag = 0x20000000u;  // CAN_ERR_FLAG
constexpr std::uint32_t kErrMask = 0x1FFFFFFFu;

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// Reads hex byte pairs (optionally '.'-separated) into data; returns the count or -1.
int parse_data(std::string_view s, std::uint8_t* data, std::size_t max, std::string& error) {
  std::size_t n = 0;
  std::size_t i = 0;
  while (i < s.size()) {
    if (s[i] == '.') {
      ++i;
      continue;
    }
    if (s[i] == '_') break;  // len8_dlc suffix, handled by the caller
    if (i + 1 >= s.size() || hex_value(s[i]) < 0 || hex_value(s[i + 1]) < 0) {
      error = "data must be pairs of hex digits";
      return -1;
    }
    if (n >= max) {
      error = "more than " + std::to_string(max) + " data bytes";
      return -1;
    }
    data[n++] = static_cast<std::uint8_t>(hex_value(s[i]) * 16 + hex_value(s[i + 1]));
    i += 2;
  }
  return static_cast<int>(n);
}

}  // namespace

std::string parse_candump_frame(std::string_view text, CanFrame& frame) {
  frame = CanFrame{};
  const std::size_t hash = text.find('#');
  if (hash == std::string_view::npos) return "no '#' between id and data";
  const std::string_view id_text = text.substr(0, hash);
  std::uint32_t id = 0;
  for (char c : id_text)
    if (hex_value(c) < 0) return "id '" + std::string(id_text) + "' is not hexadecimal";
  if (id_text.size() == 3) {
    std::from_chars(id_text.data(), id_text.data() + 3, id, 16);
    if (id > 0x7FFu) return "11-bit id " + std::string(id_text) + " exceeds 7FF";
    frame.id = id;
  } else if (id_text.size() == 8) {
    std::from_chars(id_text.data(), id_text.data() + 8, id, 16);
    if (id & kErrFlag) {
      frame.error = true;
      frame.id = id & kErrMask;
    } else if (id > 0x1FFFFFFFu) {
      return "29-bit id " + std::string(id_text) + " exceeds 1FFFFFFF";
    } else {
      frame.extended = true;
      frame.id = id;
    }
  } else {
    return "id must have 3 (11-bit) or 8 (29-bit) hex digits, got '" + std::string(id_text) + "'";
  }
  std::string_view rest = text.substr(hash + 1);
  std::string error;
  if (!rest.empty() && rest[0] == '#') {  // CAN FD
    if (frame.error) return "an error frame cannot be CAN FD";
    if (rest.size() < 2 || hex_value(rest[1]) < 0) return "CAN FD frame needs a flags digit after ##";
    const int flags = hex_value(rest[1]);
    frame.fd = true;
    frame.brs = (flags & 1) != 0;
    frame.esi = (flags & 2) != 0;
    const int n = parse_data(rest.substr(2), frame.data.data(), kMaxFdData, error);
    if (n < 0) return error;
    if (!is_valid_fd_length(static_cast<unsigned>(n)))
      return "CAN FD length " + std::to_string(n) + " is not 0-8, 12, 16, 20, 24, 32, 48 or 64";
    if (rest.find('_') != std::string_view::npos) return "a CAN FD frame has no DLC suffix";
    frame.len = static_cast<std::uint8_t>(n);
    return {};
  }
  if (!rest.empty() && (rest[0] == 'R' || rest[0] == 'r')) {
    if (frame.error) return "an error frame cannot be a remote frame";
    frame.remote = true;
    std::string_view len = rest.substr(1);
    if (!len.empty() && len[0] != '_') {
      if (len.size() > 1 && len[1] != '_') return "remote frame length must be one digit 0-8";
      if (len[0] < '0' || len[0] > '8') return "remote frame length must be 0-8";
      frame.len = static_cast<std::uint8_t>(len[0] - '0');
    }
    return {};
  }
  const int n = parse_data(rest, frame.data.data(), kMaxClassicData, error);
  if (n < 0) return error;
  frame.len = static_cast<std::uint8_t>(n);
  const std::size_t us = rest.find('_');
  if (us != std::string_view::npos) {
    const std::string_view dlc = rest.substr(us + 1);
    if (n != 8 || dlc.size() != 1 || hex_value(dlc[0]) < 9)
      return "DLC suffix _9.._F is only valid after 8 data bytes";
  }
  return {};
}

std::string parse_candump_line(std::string_view line, CandumpRecord& record) {
  auto skip_ws = [&](std::size_t p) {
    while (p < line.size() && (line[p] == ' ' || line[p] == '\t')) ++p;
    return p;
  };
  std::size_t p = skip_ws(0);
  if (p >= line.size()) return "empty line";
  if (line[p] != '(') return "expected '(' and a timestamp at the start";
  const std::size_t close = line.find(')', p);
  if (close == std::string_view::npos) return "timestamp not closed by ')'";
  const std::string_view stamp = line.substr(p + 1, close - p - 1);
  const std::size_t dot = stamp.find('.');
  if (dot == std::string_view::npos || dot == 0 || dot + 1 >= stamp.size())
    return "timestamp must be <seconds>.<fraction>";
  std::int64_t sec = 0;
  auto r = std::from_chars(stamp.data(), stamp.data() + dot, sec);
  if (r.ec != std::errc() || r.ptr != stamp.data() + dot || sec < 0)
    return "timestamp seconds are not a number";
  const std::string_view frac = stamp.substr(dot + 1);
  if (frac.size() > 9) return "timestamp fraction has more than 9 digits";
  std::int64_t frac_ns = 0;
  for (std::size_t i = 0; i < 9; ++i) {
    int digit = 0;
    if (i < frac.size()) {
      if (frac[i] < '0' || frac[i] > '9') return "timestamp fraction is not a number";
      digit = frac[i] - '0';
    }
    frac_ns = frac_ns * 10 + digit;
  }
  if (sec > 9'000'000'000) return "timestamp out of range";
  p = skip_ws(close + 1);
  std::size_t e = line.find_first_of(" \t", p);
  if (e == std::string_view::npos || e == p) return "expected an interface name and a frame";
  record.interface = std::string(line.substr(p, e - p));
  p = skip_ws(e);
  e = line.find_first_of(" \t\r", p);
  if (e == std::string_view::npos) e = line.size();
  if (p >= line.size()) return "missing frame after interface";
  std::string err = parse_candump_frame(line.substr(p, e - p), record.frame);
  if (!err.empty()) return err;
  record.frame.stamp_ns = sec * 1'000'000'000 + frac_ns;
  return {};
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
  file_ = std::make_unique<std::ifstream>(path);
  if (*file_) {
    in_ = file_.get();
  } else {
    open_error_ = path + ": cannot open candump log";
    file_.reset();
  }
}

CandumpReader::CandumpReader(std::istream& in, std::string source)
    : in_(&in), source_(std::move(source)) {}

bool CandumpReader::next(CandumpRecord& record) {
  if (!in_) return false;
  while (std::getline(*in_, buffer_)) {
    ++line_;
    std::string_view l = buffer_;
    if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
    const std::size_t b = l.find_first_not_of(" \t");
    if (b == std::string_view::npos || l[b] == '#' || l.substr(b, 2) == "//") continue;
    std::string err = parse_candump_line(l, record);
    if (err.empty()) {
      ++records_;
      return true;
    }
    ++malformed_;
    if (errors_.size() < kMaxKeptErrors) errors_.push_back({line_, err});
  }
  return false;
}

std::string CandumpReader::format_error(const CandumpLineError& e) const {
  return source_ + ":" + std::to_string(e.line) + ": " + e.message;
}

void CandumpWriter::write(const CanFrame& frame, std::string_view interface) {
  *out_ << format_candump_line(frame, interface) << '\n';
}

ReplayStats replay(CandumpReader& reader, const std::function<bool(const CandumpRecord&)>& sink,
                   const ReplayOptions& options) {
  ReplayStats stats;
  const auto start = std::chrono::steady_clock::now();
  const double speed = options.speed > 0 ? options.speed : 1.0;
  std::optional<std::int64_t> first_stamp;
  CandumpRecord rec;
  while (reader.next(rec)) {
    if (options.paced) {
      if (!first_stamp) first_stamp = rec.frame.stamp_ns;
      const auto offset = std::chrono::nanoseconds(
          static_cast<std::int64_t>(static_cast<double>(rec.frame.stamp_ns - *first_stamp) / speed));
      if (offset.count() > 0) std::this_thread::sleep_until(start + offset);
    }
    ++stats.records;
    if (!sink(rec)) {
      stats.stopped = true;
      break;
    }
  }
  stats.malformed = reader.malformed();
  stats.elapsed = std::chrono::steady_clock::now() - start;
  return stats;
}

}  // namespace ecompass::transport
