#include "atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace ecompass::cli {

namespace {

namespace fs = std::filesystem;

fs::path folder_of(const std::string& path) {
  const fs::path target(path);
  return target.has_parent_path() ? target.parent_path() : fs::path(".");
}

void sync_folder(const fs::path& dir) {
  int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (dfd >= 0) {
    ::fsync(dfd);  // make the rename durable; failure here does not lose the file
    ::close(dfd);
  }
}

// Writes `content` to a new temporary file beside `path` and syncs it. Sets `tmp` to its name.
std::string write_temporary(const std::string& path, std::string_view content, std::string& tmp) {
  const fs::path dir = folder_of(path);
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return path + ": folder '" + dir.string() + "' does not exist";
  tmp = (dir / ("." + fs::path(path).filename().string() + ".tmpXXXXXX")).string();
  int fd = ::mkstemp(tmp.data());
  if (fd < 0) return path + ": cannot create temporary file: " + std::strerror(errno);
  auto fail = [&](const char* what) {
    std::string msg = path + ": " + what + ": " + std::strerror(errno);
    ::close(fd);
    ::unlink(tmp.c_str());
    return msg;
  };
  const char* p = content.data();
  std::size_t left = content.size();
  while (left > 0) {
    ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      return fail("write failed");
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  if (::fchmod(fd, 0644) != 0) return fail("chmod failed");
  if (::fsync(fd) != 0) return fail("fsync failed");
  if (::close(fd) != 0) {
    ::unlink(tmp.c_str());
    return path + ": close failed: " + std::strerror(errno);
  }
  return {};
}

}  // namespace

std::string write_file_atomically(const std::string& path, std::string_view content) {
  OutputFiles out;
  if (std::string e = out.stage(path, content); !e.empty()) return e;
  return out.commit();
}

OutputFiles::~OutputFiles() {
  for (const Staged& s : staged_) ::unlink(s.temporary.c_str());
}

std::string OutputFiles::stage(const std::string& path, std::string_view content) {
  for (const Staged& s : staged_) {
    if (s.target == path) return path + ": written twice by one command";
  }
  std::string tmp;
  if (std::string e = write_temporary(path, content, tmp); !e.empty()) return e;
  staged_.push_back({path, tmp});
  return {};
}

std::string OutputFiles::commit() {
  std::string error;
  for (Staged& s : staged_) {
    if (!error.empty()) break;
    if (::rename(s.temporary.c_str(), s.target.c_str()) != 0) {
      error = s.target + ": rename failed: " + std::strerror(errno);
    } else {
      sync_folder(folder_of(s.target));
      s.temporary.clear();
    }
  }
  for (const Staged& s : staged_) {
    if (!s.temporary.empty()) ::unlink(s.temporary.c_str());
  }
  staged_.clear();
  return error;
}

bool read_file(const std::string& path, std::string& content, std::string& error,
               std::size_t max_bytes) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    error = path + ": cannot open: " + std::strerror(errno);
    return false;
  }
  if (!S_ISREG(st.st_mode)) {
    error = path + ": not a regular file";
    return false;
  }
  if (static_cast<std::size_t>(st.st_size) > max_bytes) {
    error = path + ": larger than " + std::to_string(max_bytes >> 20) + " MiB";
    return false;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    error = path + ": cannot open: " + std::strerror(errno);
    return false;
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) {
    error = path + ": read failed";
    return false;
  }
  content = ss.str();
  return true;
}

std::string check_not_same_file(const std::string& input, const std::string& input_option,
                                const std::string& output, const std::string& output_option) {
  std::error_code ec;
  if (output.empty() || input.empty() || !fs::exists(output, ec)) return {};
  if (fs::equivalent(input, output, ec) && !ec) {
    return output_option + " '" + output + "' is the same file as " + input_option + " '" + input +
           "': it would be replaced while being read";
  }
  return {};
}

}  // namespace ecompass::cli
