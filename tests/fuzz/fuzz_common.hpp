// Helpers shared by the libFuzzer targets: a finding must stop the run (libFuzzer reports a crash
// and saves the input), so a broken invariant traps instead of printing.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string>

namespace ecompass::fuzz {

// Aborts with `what` when `ok` is false: libFuzzer records the input as a crash.
inline void require(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz invariant broken: %s\n", what);
    std::abort();
  }
}

// A path under the source tree (reference DBCs and mappings).
inline std::string source_path(const char* relative) {
  return std::string(ECOMPASS_SOURCE_DIR) + "/" + relative;
}

}  // namespace ecompass::fuzz
