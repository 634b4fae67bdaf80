#include "atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <utility>

#include "ecompass/regular_file.hpp"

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
  // A link the kernel resolves by itself (/dev/stdout -> /proc/self/fd/1 -> "pipe:[N]") names no
  // path that could be followed: what it reaches decides (a pipe: "cannot create temporary file
  // /proc/PID/fd/pipe:[N]" before).
  if (const fs::file_status reached = fs::status(path, ec);
      fs::exists(reached) && !fs::is_regular_file(reached))
    return Unexpected(path +
                      ": exists and is not a regular file (a device, pipe, FIFO, socket or " +
                      "folder); an output is written as a new file and would replace it");
  // The file itself, named as the kernel would find it: each link followed from the real folder
  // that holds it (a textual `dir/..` would be wrong where dir is a link), as a shell's `>` does
  // (a link to a file not yet made gets the new file), and the folder made canonical, so that
  // two spellings of one file (b.log, ./b.log, /abs/b.log) are seen as one output.
  fs::path at(path);
  for (int hops = 0; fs::is_symlink(fs::symlink_status(at, ec)); ++hops) {
    const fs::path next = fs::read_symlink(at, ec);
    if (ec || hops == 40)
      return Unexpected(path + ": a symbolic link that cannot be followed (" +
                        (ec ? ec.message() : std::string("a loop of links")) + ")");
    at = next.is_absolute() ? next : fs::canonical(folder_of(at.string()), ec) / next;
    if (ec)
      return Unexpected(path + ": a symbolic link that cannot be followed (" + ec.message() + ")");
  }
  const fs::path folder = fs::canonical(folder_of(at.string()), ec);
  if (ec) {
    if (at.string() != path)
      return Unexpected(path + ": a symbolic link to " + at.string() + ", whose folder " +
                        folder_of(at.string()).string() + " does not exist");
    return path;  // creating the temporary names the missing folder
  }
  const std::string target = (folder / at.filename()).string();
  const fs::file_status st = fs::status(target, ec);
  if (fs::exists(st) && !fs::is_regular_file(st))
    return Unexpected(path + ": exists and is not a regular file (a device, FIFO, socket or " +
                      "folder); an output is written as a new file and would replace it");
  return target;
}

// Writes all of `content` to `fd`; false with errno set on failure.
bool write_all(int fd, std::string_view content) {
  const char* p = content.data();
  std::size_t left = content.size();
  while (left > 0) {
    ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  return true;
}

// An error naming `path` and what failed, after closing `fd` and removing the temporary.
Unexpected abandon_temporary(const std::string& path, const char* what, int fd,
                             const std::string& tmp) {
  Unexpected error(path + ": " + what + ": " + std::strerror(errno));
  if (fd >= 0) ::close(fd);
  ::unlink(tmp.c_str());
  return error;
}

// A new, empty temporary file beside `path`: its descriptor and name.
Expected<std::pair<int, std::string>> create_temporary(const std::string& path) {
  const fs::path dir = folder_of(path);
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    return Unexpected(path + ": folder '" + dir.string() + "' does not exist");
  std::string tmp = (dir / ("." + fs::path(path).filename().string() + ".tmpXXXXXX")).string();
  int fd = ::mkstemp(tmp.data());
  if (fd < 0) return Unexpected(path + ": cannot create temporary file: " + std::strerror(errno));
  return std::make_pair(fd, std::move(tmp));
}

// Makes a written temporary readable, durable and closed; on failure it is removed.
Expected<void> finish_temporary(const std::string& path, int fd, const std::string& tmp) {
  if (::fchmod(fd, 0644) != 0) return abandon_temporary(path, "chmod failed", fd, tmp);
  if (::fsync(fd) != 0) return abandon_temporary(path, "fsync failed", fd, tmp);
  if (::close(fd) != 0) return abandon_temporary(path, "close failed", -1, tmp);
  return {};
}

}  // namespace

Expected<void> write_file_atomically(const std::string& path, std::string_view content) {
  OutputFiles out;
  if (auto staged = out.stage(path, content); !staged) return staged;
  return out.commit();
}

OutputFiles::~OutputFiles() {
  for (const Staged& s : staged_) {
    if (s.fd >= 0) ::close(s.fd);
    ::unlink(s.temporary.c_str());
  }
}

Expected<std::size_t> OutputFiles::stream(const std::string& path) {
  const auto target = output_target(path);
  if (!target) return Unexpected(target.error());
  for (const Staged& s : staged_) {
    if (s.target == *target) return Unexpected(path + ": written twice by one command");
  }
  auto tmp = create_temporary(*target);
  if (!tmp) return Unexpected(tmp.error());
  staged_.push_back({*target, std::move(tmp->second), tmp->first});
  return staged_.size() - 1;
}

Expected<void> OutputFiles::stage(const std::string& path, std::string_view content) {
  const auto opened = stream(path);
  if (!opened) return Unexpected(opened.error());
  if (auto written = append(*opened, content); !written) return written;
  return close_staged(staged_[*opened]);
}

Expected<void> OutputFiles::append(std::size_t stream, std::string_view text) {
  if (stream >= staged_.size() || staged_[stream].fd < 0)
    return Unexpected("internal error: append to an output that is not open");
  Staged& s = staged_[stream];
  if (write_all(s.fd, text)) return {};
  broken_ = s.target + ": write failed: " + std::strerror(errno);
  return Unexpected(broken_);
}

Expected<void> OutputFiles::close_staged(Staged& s) {
  const int fd = s.fd;
  s.fd = -1;
  if (auto finished = finish_temporary(s.target, fd, s.temporary); !finished) {
    s.temporary.clear();  // finish_temporary removed it
    return finished;
  }
  return {};
}

Expected<void> OutputFiles::commit() {
  std::string error = broken_;  // a failed append: nothing is replaced
  for (Staged& s : staged_) {
    if (s.fd < 0 || !error.empty()) continue;
    if (auto closed = close_staged(s); !closed) error = closed.error();
  }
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
    if (s.fd >= 0) ::close(s.fd);
    if (!s.temporary.empty()) ::unlink(s.temporary.c_str());
  }
  staged_.clear();
  if (!error.empty()) return Unexpected(error);
  return {};
}

Expected<std::string> read_file(const std::string& path, std::size_t max_bytes) {
  return read_regular_file(path, max_bytes);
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
