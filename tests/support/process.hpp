// Child processes for multi-process tests: spawn a project binary, wait with a timeout, signal it,
// read what it printed. Every child is killed when its handle goes out of scope.
#pragma once

#include <gtest/gtest.h>
#include <sys/types.h>

#include <chrono>
#include <cstdlib>
#include <optional>
#include <string>
#include <vector>

namespace ecompass::test {

class ChildProcess {
 public:
  // Starts `argv` (argv[0] a path) with stdout and stderr sent to `output_file` (or inherited
  // when empty). Throws std::runtime_error if it cannot start.
  ChildProcess(std::vector<std::string> argv, std::string output_file = {});
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const { return pid_; }
  // Exit status (or 128 + signal) once the child ended within `timeout`, else nullopt.
  std::optional<int> wait_for(std::chrono::milliseconds timeout);
  void signal(int sig);
  // Sends SIGTERM, waits up to `grace`, then SIGKILL. Returns the exit status.
  int stop(std::chrono::milliseconds grace = std::chrono::seconds(5));
  std::string output() const;  // contents of output_file so far

 private:
  pid_t pid_ = -1;
  std::optional<int> status_;
  std::string output_file_;
};

// Absolute path of a binary in the build's bin/ directory.
std::string bin(const std::string& name);
// A fresh directory under the system temp dir, removed by the caller if wanted.
std::string make_temp_dir(const std::string& prefix);

// Base fixture of every DDS test: checks that the test runs under the network rule (a private
// namespace or the loopback whitelist) and prints which, so a log shows how it was confined.
class DdsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite();
};

}  // namespace ecompass::test
