#include "bounded_read.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace ecompass::cli {

bool read_file_bounded(const std::string& path, std::size_t max_bytes, std::string& content,
                       std::string& error) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    error = path + ": cannot open: " + std::strerror(errno);
    return false;
  }
  content.clear();
  char buf[65536];
  while (true) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      error = path + ": read failed: " + std::strerror(errno);
      ::close(fd);
      return false;
    }
    if (n == 0) break;
    if (content.size() + static_cast<std::size_t>(n) > max_bytes) {
      error = path + ": larger than " + std::to_string(max_bytes / 1024) +
              " KiB, not a calibration file";
      ::close(fd);
      return false;
    }
    content.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fd);
  return true;
}

namespace {

// Deepest nesting of arrays and objects in `text` (brackets inside strings do not count).
int nesting_depth(const std::string& text) {
  int depth = 0, deepest = 0;
  bool in_string = false, escaped = false;
  for (const char c : text) {
    if (in_string) {
      if (escaped) {
        escaped = false;
      } else if (c == '\\') {
        escaped = true;
      } else if (c == '"') {
        in_string = false;
      }
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      deepest = std::max(deepest, ++depth);
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return deepest;
}

}  // namespace

nlohmann::json parse_json_text(const std::string& text, std::string& error, int max_depth) {
  if (const int depth = nesting_depth(text); depth > max_depth) {
    error = "not valid here: arrays and objects nested " + std::to_string(depth) +
            " deep (at most " + std::to_string(max_depth) + ")";
    return nlohmann::json(nlohmann::json::value_t::discarded);
  }
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    // what() is "[json.exception.parse_error.101] parse error at line L, column C: ..." (or
    // "[json.exception.out_of_range.406] number overflow parsing '1e999'").
    const std::string what = e.what();
    const auto at = what.find("] ");
    error = "not valid JSON: " + (at == std::string::npos ? what : what.substr(at + 2));
    return nlohmann::json(nlohmann::json::value_t::discarded);
  }
}

}  // namespace ecompass::cli
