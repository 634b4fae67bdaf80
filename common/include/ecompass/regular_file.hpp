// Reads a whole regular file of bounded size: what every file the user names as a description or
// a state is read with (DBC, mapping, calibration, calibrator state), so that a device given by
// mistake or on purpose (/dev/zero, a FIFO) is refused at once instead of read until memory runs
// out, and an oversized file is refused naming its limit.
#pragma once

#include <sys/stat.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>

#include "ecompass/expected.hpp"

namespace ecompass {

// The content of `path`; an error naming it when it cannot be read, when it is not a regular file
// (a folder, a device, a FIFO) or when it is larger than `max_bytes`.
inline Expected<std::string> read_regular_file(const std::string& path, std::size_t max_bytes) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0)
    return Unexpected(path + ": cannot open: " + std::strerror(errno));
  if (!S_ISREG(st.st_mode)) return Unexpected(path + ": not a regular file");
  if (static_cast<std::size_t>(st.st_size) > max_bytes)
    return Unexpected(path + ": larger than " + std::to_string(max_bytes >> 20) + " MiB");
  std::ifstream in(path, std::ios::binary);
  if (!in) return Unexpected(path + ": cannot open: " + std::strerror(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return Unexpected(path + ": read failed");
  return ss.str();
}

}  // namespace ecompass
