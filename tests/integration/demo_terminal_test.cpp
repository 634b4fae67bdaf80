// `ecompass demo` as a user sees it (issue 13, "a first run that looks right"): in a real
// terminal (tmux, 80 and 160 columns) the live block redraws in place, so the terminal's whole
// history holds one calibration line and one headline however long it runs; through a pipe the
// demo prints plain lines without escape codes; the headline shows true heading (WMM
// declination at the simulated position) and the status block shows the headline's sample.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "process.hpp"

namespace {

using namespace std::chrono_literals;
using ecompass::test::ChildProcess;
using ecompass::test::count_occurrences;

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  for (std::string l; std::getline(ss, l);) out.push_back(l);
  return out;
}

std::size_t lines_starting(const std::string& text, const std::string& prefix) {
  std::size_t n = 0;
  for (const auto& l : lines_of(text)) n += l.rfind(prefix, 0) == 0;
  return n;
}

// Absolute path of a program on PATH (ChildProcess takes a path), empty if there is none.
std::string on_path(const std::string& name) {
  std::stringstream dirs(getenv("PATH") ? getenv("PATH") : "/usr/bin:/bin");
  for (std::string d; std::getline(dirs, d, ':');) {
    const std::string p = d + "/" + name;
    if (access(p.c_str(), X_OK) == 0) return p;
  }
  return {};
}

class DemoTerminal : public ecompass::test::ProcessTest {
 protected:
  const std::string tmux_ = on_path("tmux");
  // tmux on a socket of its own in the work dir, so the test neither sees nor disturbs a user's;
  // a new one for each terminal size. Killing a server's last session makes it exit, and on a
  // loaded machine the next new-session on the same socket could reach the exiting server and
  // fail (seen once in five suite runs beside two CPU burners: exit 1, then "no server
  // running"). demo_in_terminal() adds the socket of its size; tmux() talks to the newest.
  std::vector<std::string> sockets_;
  std::vector<std::string> tmux(std::initializer_list<std::string> args) const {
    std::vector<std::string> v{tmux_, "-S", sockets_.back()};
    v.insert(v.end(), args);
    return v;
  }
  int run(const std::vector<std::string>& argv, const std::string& out = {}) const {
    ChildProcess p(argv, out.empty() ? path("tmux.log") : out);
    return p.wait_for(20s).value_or(-1);
  }
  std::string capture() const {
    // -S - : from the start of the history, so lines that scrolled off the screen count too.
    run(tmux({"capture-pane", "-p", "-J", "-S", "-", "-t", "demo"}), path("capture.txt"));
    return ecompass::test::read_text(path("capture.txt"));
  }
  void TearDown() override {
    if (tmux_.empty()) return;
    for (const auto& socket : sockets_) run({tmux_, "-S", socket, "kill-server"});
  }

  // Runs the demo in a detached tmux window of `columns` x 40. `live` is the first screen that
  // shows a calibrated, true heading with the fusion healthy; the result is the pane's whole
  // history a few redraws later.
  std::string demo_in_terminal(int columns, std::string& live) {
    sockets_.push_back(path("tmux-" + std::to_string(columns) + ".sock"));
    const std::string demo =
        ecompass::test::bin("ecompass") + " demo --duration 40 --log-level warn";
    EXPECT_EQ(run(tmux({"new-session", "-d", "-s", "demo", "-x", std::to_string(columns), "-y",
                        "40", demo})),
              0);
    run(tmux({"set-option", "-t", "demo", "remain-on-exit", "on"}));
    const auto until = std::chrono::steady_clock::now() + 60s;
    while (live.empty() && std::chrono::steady_clock::now() < until) {
      std::this_thread::sleep_for(1s);
      const std::string screen = capture();
      if (screen.find("calibration #") != std::string::npos &&
          screen.find("deg true") != std::string::npos &&
          std::regex_search(screen, std::regex(R"(OK +fusion\s+heading)")))
        live = screen;
    }
    std::this_thread::sleep_for(5s);  // a few more redraws
    return capture();
  }
};

TEST_F(DemoTerminal, RedrawsInPlaceAt80And160Columns) {
  if (tmux_.empty()) GTEST_SKIP() << "tmux is not installed (./run installs it)";
  for (int columns : {80, 160}) {
    SCOPED_TRACE("columns " + std::to_string(columns));
    std::string live;
    const std::string screen = demo_in_terminal(columns, live);
    std::printf("[ screen ] %d columns:\n%s\n", columns, screen.c_str());
    ASSERT_NE(screen.find("calibration #"), std::string::npos) << "never calibrated";
    EXPECT_EQ(lines_starting(screen, "calibration"), 1u) << "stale calibration lines left";
    EXPECT_EQ(lines_starting(screen, "heading"), 1u) << "stale headlines left";
    EXPECT_EQ(lines_starting(screen, "  truth"), 1u);
    for (const auto& l : lines_of(screen))
      EXPECT_LT(l.size(), static_cast<std::size_t>(columns)) << "a line wraps: " << l;
    // True heading with the WMM declination of the default position (Berlin, about +5 deg), and
    // the fusion's status row showing the headline's sample, not an older one.
    ASSERT_FALSE(live.empty()) << "the fusion never showed a healthy heading";
    std::smatch m;
    const std::regex headline(
        R"(heading +[0-9.]+ deg true \(magnetic +[0-9.]+, declination \+([0-9.]+)\))");
    ASSERT_TRUE(std::regex_search(live, m, headline)) << live;
    EXPECT_GT(std::stod(m[1]), 3.0);
    EXPECT_LT(std::stod(m[1]), 8.0);
    EXPECT_EQ(count_occurrences(live, m[0]), 2u) << "the fusion row and the headline differ";
    run(tmux({"kill-session", "-t", "demo"}));
  }
}

TEST_F(DemoTerminal, APipeGetsPlainLinesWithoutEscapeCodes) {
  ChildProcess demo(cmd({"demo", "--duration", "12", "--log-level", "warn"}), path("demo.txt"));
  ASSERT_EQ(demo.wait_for(60s).value_or(-1), 0) << demo.output();
  const std::string out = demo.output();
  EXPECT_EQ(out.find('\033'), std::string::npos) << "escape codes in piped output:\n" << out;
  EXPECT_GE(lines_starting(out, "calibration"), 5u) << "one block per second expected:\n" << out;
  EXPECT_NE(out.find("demo finished"), std::string::npos) << out;
}

// A reader that cannot open its bus ends the demo saying so, with the reason from its log (it
// used to end as "demo finished: 0 headings received", the cause in the reader's log only).
TEST_F(DemoTerminal, AReaderThatFailsIsNamedWithItsReason) {
  ChildProcess demo(cmd({"demo", "--can", "nosuchcan0", "--duration", "20", "--log-level", "warn"}),
                    path("demo.txt"));
  ASSERT_EQ(demo.wait_for(60s).value_or(-1), 1) << demo.output();
  const std::string out = demo.output();
  EXPECT_NE(out.find("reader exited with status 1: "), std::string::npos) << out;
  EXPECT_NE(out.find("cannot open the frame source"), std::string::npos) << out;
  EXPECT_NE(out.find("demo finished: 0 headings received"), std::string::npos) << out;
}

}  // namespace
