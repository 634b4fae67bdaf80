// Durable file replacement: a reader sees the old content or the new, never a mix.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace ecompass::cli {

// Writes `content` to `path` atomically (temporary file in the same directory, write, fsync,
// rename, fsync of the directory). Returns an error message naming the path, or empty.
std::string write_file_atomically(const std::string& path, std::string_view content);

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

  // Returns an error message naming the path, or empty.
  std::string stage(const std::string& path, std::string_view content);
  // Renames every staged file over its target, then syncs the directories. Error or empty.
  std::string commit();

 private:
  struct Staged {
    std::string target;
    std::string temporary;
  };
  std::vector<Staged> staged_;
};

// Reads a whole regular file of at most `max_bytes`; returns false and sets `error` (naming the
// path) when it cannot, when it is not a regular file (a folder, /dev/zero) or when it is larger.
bool read_file(const std::string& path, std::string& content, std::string& error,
               std::size_t max_bytes = std::size_t{1} << 30);

// Refuses an output that is the same file as an input (it would be replaced while being read):
// returns an error naming both options, or empty. Paths that do not exist yet never match.
std::string check_not_same_file(const std::string& input, const std::string& input_option,
                                const std::string& output, const std::string& output_option);

}  // namespace ecompass::cli
