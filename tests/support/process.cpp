#include "process.hpp"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "atomic_file.hpp"

#ifndef ECOMPASS_BIN_DIR
#define ECOMPASS_BIN_DIR "."
#endif

namespace ecompass::test {

std::string read_text(const std::string& path) {
  return ecompass::cli::read_file(path).value_or(std::string());
}

std::string bin(const std::string& name) {
  return std::string(ECOMPASS_BIN_DIR) + "/" + name;
}

std::string make_temp_dir(const std::string& prefix) {
  std::string tmpl =
      std::string(std::getenv("TMPDIR") ? std::getenv("TMPDIR") : "/tmp") + "/" + prefix + "XXXXXX";
  if (::mkdtemp(tmpl.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
  return tmpl;
}

CommandRun run_ecompass(const std::vector<std::string>& args, const std::string& work_dir,
                        std::chrono::seconds timeout) {
  std::vector<std::string> argv{bin("ecompass")};
  argv.insert(argv.end(), args.begin(), args.end());
  static int serial = 0;
  ChildProcess child(argv, work_dir + "/run" + std::to_string(++serial) + ".out");
  CommandRun r;
  r.status = child.wait_for(timeout).value_or(-1);
  if (r.status == -1) child.stop(std::chrono::seconds(1), SIGKILL);
  r.output = child.output();
  return r;
}

int time_scale() {
  return ECOMPASS_TEST_TIME_SCALE;
}

bool eventually(const std::function<bool()>& ok, std::chrono::milliseconds timeout,
                std::chrono::milliseconds poll) {
  const auto deadline = std::chrono::steady_clock::now() + timeout * time_scale();
  while (std::chrono::steady_clock::now() < deadline) {
    if (ok()) return true;
    std::this_thread::sleep_for(poll);
  }
  return ok();
}

namespace {
std::vector<std::string> split_cells(const std::string& line) {
  std::vector<std::string> cells;
  std::istringstream in(line);
  for (std::string cell; std::getline(in, cell, ',');) cells.push_back(cell);
  return cells;
}
}  // namespace

std::vector<CsvRow> csv_rows(const std::string& text, const std::string& first_column) {
  std::vector<CsvRow> rows;
  std::vector<std::string> header;
  const std::size_t complete = text.rfind('\n');
  if (complete == std::string::npos) return rows;
  std::istringstream in(text.substr(0, complete + 1));
  for (std::string line; std::getline(in, line);) {
    if (header.empty()) {
      if (line.rfind(first_column + ",", 0) == 0) header = split_cells(line);
      continue;
    }
    const auto cells = split_cells(line);
    if (cells.size() < header.size()) continue;  // a log line between rows
    CsvRow row;
    for (std::size_t i = 0; i < header.size(); ++i) row[header[i]] = cells[i];
    rows.push_back(std::move(row));
  }
  return rows;
}

bool have_program(const std::string& name) {
  return std::system(("command -v " + name + " >/dev/null 2>&1").c_str()) == 0;
}

std::size_t count_occurrences(const std::string& text, const std::string& needle) {
  std::size_t n = 0;
  for (auto at = text.find(needle); at != std::string::npos; at = text.find(needle, at + 1)) ++n;
  return n;
}

void DdsTest::SetUpTestSuite() {
  const char* loopback = std::getenv("ECOMPASS_LOOPBACK");
  const char* ns = std::getenv("ECOMPASS_NETNS");
  if (loopback == nullptr || std::string(loopback) != "1") {
    FAIL() << "DDS tests must run confined: start them through tests/support/in_private_netns.sh "
              "(ctest does) or set ECOMPASS_LOOPBACK=1";
  }
  std::printf("[ confined ] network namespace: %s; participants whitelisted to 127.0.0.1\n",
              ns ? ns : "none (loopback whitelist only)");
}

}  // namespace ecompass::test
