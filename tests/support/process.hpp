// Child processes for multi-process tests: spawn a project binary, wait with a timeout, signal it,
// read what it printed. Every child is killed when its handle goes out of scope.
#pragma once

#include <gtest/gtest.h>

#include <chrono>
#include <cstddef>
#include <functional>
#include <initializer_list>
#include <map>
#include <string>
#include <vector>

#include "child_process.hpp"

namespace ecompass::test {

// Child processes: the same helper the demo uses (components/io/child_process.hpp).
using ChildProcess = ecompass::cli::ChildProcess;

// Absolute path of a binary in the build's bin/ directory.
std::string bin(const std::string& name);
// Contents of a text file; empty when it cannot be read (a child that wrote nothing yet).
std::string read_text(const std::string& path);
// A fresh directory under the system temp dir, removed by the caller if wanted.
std::string make_temp_dir(const std::string& prefix);
// Whether `name` is a program on PATH (for skipping a test that needs it, with the reason).
bool have_program(const std::string& name);
// How often `needle` occurs in `text` (overlapping occurrences counted).
std::size_t count_occurrences(const std::string& text, const std::string& needle);

// How many times longer than a plain build's the waits of the multi-process tests are. A wait is
// a bound on how long a healthy run takes, and a sanitizer build runs every process several times
// slower: 1, 3 under ASan + UBSan, 5 under TSan (ECOMPASS_TEST_TIME_SCALE, set by CMake from
// ECOMPASS_SANITIZE). eventually() applies it; a test applies it to a run length it gives a child.
int time_scale();

// Polls `ok` every `poll` until it holds or `timeout` x time_scale() has passed; its last answer.
bool eventually(const std::function<bool()>& ok, std::chrono::milliseconds timeout,
                std::chrono::milliseconds poll = std::chrono::milliseconds(20));

// One CSV data row: column name -> cell text.
using CsvRow = std::map<std::string, std::string>;
// The data rows of CSV a child printed (`ecompass echo --csv`, a log file): the lines after the
// first header line that starts with `first_column`. Log lines between rows (fewer cells than
// the header) and a last line not yet ended by a newline (still being written) are skipped.
std::vector<CsvRow> csv_rows(const std::string& text, const std::string& first_column);

// What a finished run of a project command left: its exit status (-1: did not end within the
// timeout, then killed) and everything it printed (stdout and stderr).
struct CommandRun {
  int status = -1;
  std::string output;
  bool printed(const std::string& text) const { return output.find(text) != std::string::npos; }
};
// Runs `ecompass ARGS...` to completion (killed after `timeout`), output into `work_dir`.
CommandRun run_ecompass(const std::vector<std::string>& args, const std::string& work_dir,
                        std::chrono::seconds timeout = std::chrono::seconds(60));

// Base fixture of every DDS test: checks that the test runs under the network rule (a private
// namespace or the loopback whitelist) and prints which, so a log shows how it was confined.
class DdsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite();
};

// Base of multi-process DDS tests: a fresh work directory, and the project's command line.
class ProcessTest : public DdsTest {
 protected:
  std::string dir_ = make_temp_dir("ecompass_test_");
  std::string path(const std::string& name) const { return dir_ + "/" + name; }
  // {bin("ecompass"), args...}
  std::vector<std::string> cmd(std::initializer_list<std::string> args) const {
    std::vector<std::string> v{bin("ecompass")};
    v.insert(v.end(), args);
    return v;
  }
};

}  // namespace ecompass::test
