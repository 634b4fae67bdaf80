// Durable file replacement: a reader sees the old content or the new, never a mix.
#pragma once

#include <string>
#include <string_view>

namespace ecompass::cli {

// Writes `content` to `path` atomically (temporary file in the same directory, write, fsync,
// rename, fsync of the directory). Returns an error message naming the path, or empty.
std::string write_file_atomically(const std::string& path, std::string_view content);

// Reads a whole file; returns false and sets `error` (naming the path) when it cannot.
bool read_file(const std::string& path, std::string& content, std::string& error);

}  // namespace ecompass::cli
