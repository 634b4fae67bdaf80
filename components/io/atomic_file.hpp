// Durable file replacement: a reader sees the old content or the new, never a mix.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "ecompass/expected.hpp"

namespace ecompass::cli {

// Writes `content` to `path` atomically (temporary file in the same directory, write, fsync,
// rename, fsync of the directory). A symbolic link is followed (its target is replaced); a path
// that exists but is not a regular file (a device, FIFO, folder) is refused. The error names the
// path.
Expected<void> write_file_atomically(const std::string& path, std::string_view content);

// A command's outputs, replaced together or not at all: stage() writes each one to a temporary
// file beside its target (so a missing folder or a full disk is found before anything is
// replaced), commit() renames them all into place. Temporary files not committed are removed
// when the set goes away, so a command that fails half-way leaves every previous output intact.
class OutputFiles {
 public:
  OutputFiles() = default;
  ~OutputFiles();
  OutputFiles(const OutputFiles&) = delete;
  OutputFiles& operator=(const OutputFiles&) = delete;

  // The error names the path.
  Expected<void> stage(const std::string& path, std::string_view content);
  // An output too large to hold in memory: opens its temporary file and returns a handle for
  // append(), which writes through. A failed append() makes commit() replace nothing.
  Expected<std::size_t> stream(const std::string& path);
  Expected<void> append(std::size_t stream, std::string_view text);
  // Syncs and closes the streamed files, then renames every staged file over its target and
  // syncs the directories.
  Expected<void> commit();

 private:
  struct Staged {
    std::string target;
    std::string temporary;
    int fd = -1;  // open while streamed
  };
  Expected<void> close_staged(Staged& s);
  std::vector<Staged> staged_;
  std::string broken_;  // the first failed append's error
};

// The content of a whole regular file of at most `max_bytes` (ecompass::read_regular_file); an
// error (naming the path) when it cannot be read, when it is not a regular file (a folder,
// /dev/zero) or when it is larger.
Expected<std::string> read_file(const std::string& path,
                                std::size_t max_bytes = std::size_t{1} << 30);

// Refuses an output that is the same file as an input (it would be replaced while being read):
// the error names both options. Paths that do not exist yet never match.
Expected<void> check_not_same_file(const std::string& input, const std::string& input_option,
                                   const std::string& output, const std::string& output_option);

}  // namespace ecompass::cli
