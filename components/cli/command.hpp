// One subcommand of the `ecompass` binary.
//
// Each subcommand lives in its own source file and exposes one `add_<name>_command()` function
// (declared in commands.hpp). It adds a CLI11 subcommand whose options fill a config struct, and
// sets `Command::run` to the function that executes it. Parsing never calls exit(): errors come
// back to main() as exit codes.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdio>
#include <functional>
#include <string>

#include "ecompass/expected.hpp"

namespace ecompass::cli {

// Exit codes shared by every subcommand.
enum ExitCode : int {
  kExitOk = 0,
  kExitFailure = 1,      // fatal error: bad input, I/O error, rejected result
  kExitUsage = 2,        // command line could not be parsed, or an option's value is refused
  kExitPoorQuality = 3,  // result written, but flagged poor (see the command's help)
};

// Prints "ecompass COMMAND: MESSAGE" on stderr and returns `code`: how a command ends with an
// error.
inline int report_failure(const char* command, const std::string& message,
                          int code = kExitFailure) {
  std::fprintf(stderr, "ecompass %s: %s\n", command, message.c_str());
  return code;
}

struct Command {
  // Set by the selected subcommand's callback; returns the process exit code.
  std::function<int()> run;
  // Optional, set beside `run`: the refusals of option combinations that no single option's
  // check can see (two sources, two declinations, a filter name). main() calls it once a
  // --config file is applied and before --print-config, so a printout never shows a config the
  // run would refuse; an error is a usage error (exit 2).
  std::function<Expected<void>()> check;
};

}  // namespace ecompass::cli
