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

// Where an output named `path` is written: through symbolic links (the file a link names is
// replaced, not the link), and refused when it exists but is not a regular file. The rename
// that makes a write atomic would otherwise replace a device (/dev/null, /dev/full), a FIFO or
// a link with a regular file.
Expected<std::string> output_target(const std::string& path) {
  if (path.empty()) return Unexpected("an output path is empty");
  std::error_code ec;
  const fs::file_status link = fs::symlink_status(path, ec);
  if (!fs::exists(link)) return path;  // a new file
  std::string target = path;
  if (fs::is_symlink(link)) {
    const fs::path resolved = fs::canonical(path, ec);
    if (ec)
      return Unexpected(path + ": a symbolic link to a file that does not exist or cannot be " +
                        "resolved (" + ec.message() + "); name the file itself");
    target = resolved.string();
  }
  const fs::file_status st = fs::status(target, ec);
  if (fs::exists(st) && !fs::is_regular_file(st))
    return Unexpected(path + ": exists and is not a regular file (a device, FIFO, socket or " +
                      "folder); an output is written as a new file and would replace it");
  return target;
}

// Writes `content` to a new temporary file beside `path` and syncs it; the temporary's name.
Expected<std::string> write_temporary(const std::string& path, std::string_view content) {
  const fs::path dir = folder_of(path);
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    return Unexpected(path + ": folder '" + dir.string() + "' does not exist");
  std::string tmp = (dir / ("." + fs::path(path).filename().string() + ".tmpXXXXXX")).string();
  int fd = ::mkstemp(tmp.data());
  if (fd < 0) return Unexpected(path + ": cannot create temporary file: " + std::strerror(errno));
  auto fail = [&](const char* what) {
    Unexpected error(path + ": " + what + ": " + std::strerror(errno));
    ::close(fd);
    ::unlink(tmp.c_str());
    return error;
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
    Unexpected error(path + ": close failed: " + std::strerror(errno));
    ::unlink(tmp.c_str());
    return error;
  }
  return tmp;
}

}  // namespace

Expected<void> write_file_atomically(const std::string& path, std::string_view content) {
  OutputFiles out;
  if (auto staged = out.stage(path, content); !staged) return staged;
  return out.commit();
}

OutputFiles::~OutputFiles() {
  for (const Staged& s : staged_) ::unlink(s.temporary.c_str());
}

Expected<void> OutputFiles::stage(const std::string& path, std::string_view content) {
  const auto target = output_target(path);
  if (!target) return Unexpected(target.error());
  for (const Staged& s : staged_) {
    if (s.target == *target) return Unexpected(path + ": written twice by one command");
  }
  auto tmp = write_temporary(*target, content);
  if (!tmp) return Unexpected(tmp.error());
  staged_.push_back({*target, *std::move(tmp)});
  return {};
}

Expected<void> OutputFiles::commit() {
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
  if (!error.empty()) return Unexpected(error);
  return {};
}

Expected<std::string> read_file(const std::string& path, std::size_t max_bytes) {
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

Expected<void> check_not_same_file(const std::string& input, const std::string& input_option,
                                   const std::string& output, const std::string& output_option) {
  std::error_code ec;
  if (output.empty() || input.empty() || !fs::exists(output, ec)) return {};
  if (fs::equivalent(input, output, ec) && !ec) {
    return Unexpected(output_option + " '" + output + "' is the same file as " + input_option +
                      " '" + input + "': it would be replaced while being read");
  }
  return {};
}

}  // namespace ecompass::cli
