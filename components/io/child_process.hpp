// A child process of a project tool (the demo's components, a test's or a benchmark's
// programs): started with posix_spawn, stdout and stderr into one file, polled without blocking,
// stopped by a signal with a grace period, killed if its handle goes away while it still runs.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <csignal>
#include <optional>
#include <string>
#include <vector>

namespace ecompass::cli {

class ChildProcess {
 public:
  // Starts `argv` (argv[0] a path) with stdout and stderr sent to `output_file` (or inherited
  // when empty). Throws std::runtime_error naming the program if it cannot start.
  explicit ChildProcess(std::vector<std::string> argv, std::string output_file = {});
  // SIGKILL if still running: a failed test or an exception must not leave programs behind.
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const { return pid_; }
  // Exit status (or 128 + signal) once the child ended within `timeout`, else nullopt.
  std::optional<int> wait_for(std::chrono::milliseconds timeout);
  bool running() { return !wait_for(std::chrono::milliseconds(0)); }
  // Exit status once known (after wait_for/running/stop saw the end).
  std::optional<int> status() const { return status_; }
  void signal(int sig);
  // Sends `first_signal`, waits up to `grace`, then SIGKILL. Returns the exit status.
  int stop(std::chrono::milliseconds grace = std::chrono::seconds(5), int first_signal = SIGTERM);
  const std::string& output_file() const { return output_file_; }
  std::string output() const;  // contents of output_file so far

 private:
  pid_t pid_ = -1;
  std::optional<int> status_;
  std::string output_file_;
};

}  // namespace ecompass::cli
