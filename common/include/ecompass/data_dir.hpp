// Where one of the project's data folders (deploy/can, deploy/wmm) is found at run time.
//
// Beside the running binary first, so that an installed binary reads its installed data and not a
// source tree that may since have changed or gone: PREFIX/bin/ecompass -> PREFIX/share/ecompass/
// NAME (`cmake --install`), a build tree's build/bin/ecompass -> ../../deploy/NAME; else
// `compiled`, the source tree's folder the binary was built from (which an error then names).
#pragma once

#include <unistd.h>

#include <filesystem>
#include <string>

namespace ecompass {

// `probe` is a file the folder must hold to count as found.
inline std::string data_dir(const std::string& name, const std::string& compiled,
                            const std::string& probe) {
  const auto holds = [&](const std::string& dir) {
    return ::access((dir + "/" + probe).c_str(), R_OK) == 0;
  };
  char buf[4096];
  const ssize_t n = ::readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n > 0) {
    const std::string exe(buf, static_cast<std::size_t>(n));
    const std::string bin = exe.substr(0, exe.find_last_of('/'));
    for (const std::string& rel : {"/../share/ecompass/" + name, "/../../deploy/" + name})
      if (holds(bin + rel)) return std::filesystem::path(bin + rel).lexically_normal().string();
  }
  return compiled;
}

}  // namespace ecompass
