// Component configuration through the real entry point: `ecompass COMPONENT --config F.yaml`.
// A key sets the option of the same long name, the command line overrides the file, and every
// mistake (missing file, unknown key, bad value, malformed YAML) is a usage error naming it.
// `--print-config` shows the effective options, which is what these tests read; the live effect
// (a component really on the file's domain and sensor) is checked in tests/integration/config_test.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "process.hpp"
#include "scoped_env.hpp"

namespace {

using ecompass::test::CommandRun;

class ComponentConfig : public ::testing::Test {
 protected:
  std::string dir_ = ecompass::test::make_temp_dir("yaml_config");

  std::string write(const std::string& name, const std::string& text) const {
    const std::string p = dir_ + "/" + name;
    std::ofstream(p) << text;
    return p;
  }
  CommandRun ecompass(const std::vector<std::string>& args) const {
    return ecompass::test::run_ecompass(args, dir_);
  }
  static bool has(const CommandRun& r, const std::string& text) { return r.printed(text); }
};

TEST_F(ComponentConfig, EveryComponentTakesItsOptionsFromTheFile) {
  const auto cfg =
      write("c1.yaml", "sensor-id: front\ndomain: 7\nloopback: true\nlog-level: debug\n");
  for (const char* component : {"fusion", "calibrator", "reader", "demo"}) {
    const CommandRun r = ecompass({component, "--config", cfg, "--print-config"});
    ASSERT_EQ(r.status, 0) << component << ": " << r.output;
    EXPECT_TRUE(has(r, "sensor-id: front")) << component << ": " << r.output;
    EXPECT_TRUE(has(r, "domain: 7")) << component << ": " << r.output;
    EXPECT_TRUE(has(r, "loopback: true")) << component << ": " << r.output;
    EXPECT_TRUE(has(r, "log-level: debug")) << component << ": " << r.output;
  }
  const CommandRun echo =
      ecompass({"status", "--config", write("c1s.yaml", "domain: 9\n"), "--print-config"});
  ASSERT_EQ(echo.status, 0) << echo.output;
  EXPECT_TRUE(has(echo, "domain: 9")) << echo.output;
}

// The demo always runs on loopback: its printout says so, and a false (a file shared with the
// components) is refused rather than ignored.
TEST_F(ComponentConfig, TheDemoIsAlwaysOnLoopbackAndSaysSo) {
  const CommandRun printed = ecompass({"demo", "--print-config"});
  ASSERT_EQ(printed.status, 0) << printed.output;
  EXPECT_TRUE(has(printed, "loopback: true")) << printed.output;
  const CommandRun off =
      ecompass({"demo", "--config", write("d_off.yaml", "loopback: false\n"), "--print-config"});
  EXPECT_EQ(off.status, 2) << off.output;
  EXPECT_TRUE(has(off, "the demo always runs on loopback")) << off.output;
  EXPECT_EQ(ecompass({"demo", "--loopback=false", "--duration", "1"}).status, 2);
  // An id its calibrator would refuse ends in "0 headings" with no reason: refused up front.
  const CommandRun id = ecompass({"demo", "--sensor-id", "a b", "--print-config"});
  EXPECT_EQ(id.status, 2) << id.output;
  EXPECT_TRUE(has(id, "--sensor-id 'a b': 1-32 letters, digits")) << id.output;
}

TEST_F(ComponentConfig, ComponentOptionsAndListsComeFromTheFile) {
  const auto cfg =
      write("c2.yaml", "filter: ukf\nstrength: 40\nposition: [52.5, 13.4, 34]\nstale-after: 0.8\n");
  const CommandRun r = ecompass({"fusion", "--config", cfg, "--print-config"});
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_TRUE(has(r, "filter: ukf")) << r.output;
  EXPECT_TRUE(has(r, "strength: 40")) << r.output;
  EXPECT_TRUE(has(r, "position: [52.5, 13.4, 34]")) << r.output;
  EXPECT_TRUE(has(r, "stale-after: 0.8")) << r.output;
}

TEST_F(ComponentConfig, TheCommandLineOverridesTheFile) {
  const auto cfg = write("c3.yaml", "sensor-id: front\ndomain: 7\n");
  const CommandRun r = ecompass({"fusion", "--config", cfg, "--domain", "9", "--print-config"});
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_TRUE(has(r, "domain: 9")) << r.output;
  EXPECT_TRUE(has(r, "sensor-id: front")) << r.output;
}

// --print-config shows what is in effect: the reader's default sensor id, but none for the
// calibrator and the fusion, which serve every module when not given one (they printed
// "sensor-id: imu0", which read back as a config pinned them to that module); the default
// domain, or the one ECOMPASS_DOMAIN chose, as a comment (a value would pin it when read back).
TEST_F(ComponentConfig, WithoutAFileTheDefaultsInEffectArePrinted) {
  ecompass::test::ScopedEnv domain("ECOMPASS_DOMAIN");
  domain.unset();
  const CommandRun reader = ecompass({"reader", "--print-config"});
  ASSERT_EQ(reader.status, 0) << reader.output;
  EXPECT_TRUE(has(reader, "sensor-id: imu0")) << reader.output;
  EXPECT_TRUE(has(reader, "domain: 0")) << reader.output;
  for (const char* component : {"calibrator", "fusion"}) {
    const CommandRun r = ecompass({component, "--print-config"});
    ASSERT_EQ(r.status, 0) << r.output;
    EXPECT_FALSE(has(r, "sensor-id")) << component << ": " << r.output;
  }
  domain.set("69");
  const CommandRun env = ecompass({"fusion", "--print-config"});
  const CommandRun given = ecompass({"fusion", "--print-config", "--domain", "3"});
  ASSERT_EQ(env.status, 0) << env.output;
  EXPECT_TRUE(has(env, "# domain: 69   (from ECOMPASS_DOMAIN)")) << env.output;
  EXPECT_FALSE(has(env, "\ndomain:") || env.output.rfind("domain:", 0) == 0) << env.output;
  EXPECT_TRUE(has(given, "domain: 3")) << given.output;
  EXPECT_FALSE(has(given, "ECOMPASS_DOMAIN")) << given.output;
}

// The default domain is printed as a comment too: as a value, the printout read back as a
// config would pin domain 0, and ECOMPASS_DOMAIN set later would be ignored with a warning.
TEST_F(ComponentConfig, ADefaultTheEnvironmentReplacesIsPrintedAsAComment) {
  ecompass::test::ScopedEnv domain("ECOMPASS_DOMAIN");
  domain.unset();
  const CommandRun printed = ecompass({"fusion", "--print-config"});
  ASSERT_EQ(printed.status, 0) << printed.output;
  EXPECT_TRUE(has(printed, "# domain: 0   (the default; ECOMPASS_DOMAIN replaces it)"))
      << printed.output;
  EXPECT_FALSE(has(printed, "\ndomain:") || printed.output.rfind("domain:", 0) == 0)
      << printed.output;
  const std::string cfg = write("printed.yaml", printed.output);
  domain.set("11");
  const CommandRun back = ecompass({"fusion", "--config", cfg, "--print-config"});
  ASSERT_EQ(back.status, 0) << back.output;
  EXPECT_TRUE(has(back, "# domain: 11   (from ECOMPASS_DOMAIN)")) << back.output;
  EXPECT_FALSE(has(back, "warning")) << back.output;
}

// The reader takes one source. One given on the command line replaces the file's, as any option
// given there replaces the file's (`can: can0` in reader.yaml, run with --candump, used to be
// refused as two sources); two in the file stay refused (APrintoutNeverShowsAConfigTheRunRefuses).
TEST_F(ComponentConfig, ASourceOnTheCommandLineReplacesTheFilesSource) {
  const auto cfg = write("live.yaml", "can: can0\nsensor-id: front\n");
  const CommandRun replay =
      ecompass({"reader", "--config", cfg, "--candump", "/tmp/drive.log", "--print-config"});
  ASSERT_EQ(replay.status, 0) << replay.output;
  EXPECT_TRUE(has(replay, "candump: /tmp/drive.log")) << replay.output;
  EXPECT_FALSE(has(replay, "can: can0")) << replay.output;
  EXPECT_TRUE(has(replay, "sensor-id: front")) << replay.output;  // the rest of the file holds
  const CommandRun sim = ecompass({"reader", "--config", cfg, "--sim", "static", "--print-config"});
  ASSERT_EQ(sim.status, 0) << sim.output;
  EXPECT_TRUE(has(sim, "sim: static")) << sim.output;
  EXPECT_FALSE(has(sim, "can: can0")) << sim.output;
  // Two on the command line are still two.
  const CommandRun both = ecompass(
      {"reader", "--config", cfg, "--sim", "static", "--candump", "x.log", "--print-config"});
  EXPECT_EQ(both.status, 2) << both.output;
  EXPECT_TRUE(has(both, "give one source")) << both.output;
  const CommandRun help = ecompass({"reader", "--help"});
  EXPECT_TRUE(has(help, "Source (give one)")) << help.output;
  // An option of the file's source that the replacing one lacks is refused, saying why.
  const auto paced = write("paced.yaml", "candump: drive.log\npace: true\n");
  const CommandRun sim_paced =
      ecompass({"reader", "--config", paced, "--sim", "static", "--print-config"});
  EXPECT_EQ(sim_paced.status, 2) << sim_paced.output;
  EXPECT_TRUE(has(sim_paced,
                  "--pace requires --candump (in `ecompass reader`; the file's "
                  "--candump was replaced by --sim on the command line)"))
      << sim_paced.output;
}

// What --print-config prints is a config file each component takes back unchanged (the demo's
// default --position used to print as one string "[52.5163,13.3777,35]", which it then refused).
TEST_F(ComponentConfig, PrintedConfigReadsBackUnchanged) {
  for (const char* component : {"reader", "calibrator", "fusion", "demo"}) {
    const CommandRun printed = ecompass({component, "--print-config"});
    ASSERT_EQ(printed.status, 0) << component << ": " << printed.output;
    const std::string cfg = write(std::string(component) + "_printed.yaml", printed.output);
    const CommandRun again = ecompass({component, "--config", cfg, "--print-config"});
    ASSERT_EQ(again.status, 0) << component << ": " << again.output;
    EXPECT_EQ(again.output, printed.output) << component;
  }
}

TEST_F(ComponentConfig, AMissingFileIsAUsageError) {
  const CommandRun r = ecompass({"fusion", "--config", dir_ + "/nope.yaml", "--print-config"});
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_TRUE(has(r, "nope.yaml")) << r.output;
  const CommandRun d = ecompass({"fusion", "--config", dir_, "--print-config"});
  EXPECT_EQ(d.status, 2) << d.output;
  EXPECT_TRUE(has(d, "not a regular file")) << d.output;
}

TEST_F(ComponentConfig, AnUnknownKeyIsRefusedWithItsLine) {
  const auto cfg = write("c4.yaml", "domain: 3\nsensor_idd: front\n");
  const CommandRun r = ecompass({"fusion", "--config", cfg, "--print-config"});
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_TRUE(has(r, "c4.yaml:2")) << r.output;
  EXPECT_TRUE(has(r, "'sensor_idd' is not an option of `ecompass fusion`")) << r.output;
}

TEST_F(ComponentConfig, ValuesAreCheckedLikeFlags) {
  const CommandRun r =
      ecompass({"fusion", "--config", write("c5.yaml", "domain: 999\n"), "--print-config"});
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_TRUE(has(r, "c5.yaml:1")) << r.output;
  EXPECT_TRUE(has(r, "domain")) << r.output;
  const CommandRun n =
      ecompass({"fusion", "--config", write("c6.yaml", "position: [1, 2]\n"), "--print-config"});
  EXPECT_EQ(n.status, 2) << n.output;
  EXPECT_TRUE(has(n, "position")) << n.output;
}

// `domain:` with nothing after it used to leave the default in place without a word.
TEST_F(ComponentConfig, AKeyWithoutAValueIsRefusedWithItsLine) {
  for (const char* text : {"sensor-id: front\ndomain:\n", "sensor-id: front\ndomain: []\n",
                           "sensor-id: front\ndomain: ~\n"}) {
    const CommandRun r =
        ecompass({"fusion", "--config", write("c10.yaml", text), "--print-config"});
    EXPECT_EQ(r.status, 2) << text << r.output;
    EXPECT_TRUE(has(r, "c10.yaml:2")) << text << r.output;
    EXPECT_TRUE(has(r, "'domain' has no value")) << text << r.output;
  }
}

// `loopback: 2` was read as true, `domain: 0x10` as 16 and `domain: 010` as 8, and a second
// YAML document after `---` was ignored.
TEST_F(ComponentConfig, FlagsNumbersAndDocumentsAreCheckedAsOnTheCommandLine) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"loopback: 2\n", "'loopback' is a flag: true or false, got '2'"},
      {"domain: 0x10\n", "'0x10' is not a whole decimal number"},
      {"domain: 010\n", "'010' has a leading zero"},
      {"samples: -1\n", "'-1' is negative"},
      {"domain: 7\n---\ndomain: 8\n", "c11.yaml:3: a second YAML document"},
  };
  for (const auto& [text, message] : cases) {
    const CommandRun r =
        ecompass({"fusion", "--config", write("c11.yaml", text), "--print-config"});
    EXPECT_EQ(r.status, 2) << text << r.output;
    EXPECT_TRUE(has(r, message)) << text << r.output;
  }
  const CommandRun yes =
      ecompass({"fusion", "--config", write("c12.yaml", "loopback: True\n"), "--print-config"});
  ASSERT_EQ(yes.status, 0) << yes.output;
  EXPECT_TRUE(has(yes, "loopback: true")) << yes.output;
}

TEST_F(ComponentConfig, MalformedYamlNamesTheLine) {
  const CommandRun r = ecompass(
      {"fusion", "--config", write("c7.yaml", "sensor-id: front\ndomain: [7\n"), "--print-config"});
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_TRUE(has(r, "c7.yaml:")) << r.output;
  const CommandRun nested = ecompass(
      {"fusion", "--config", write("c8.yaml", "fusion:\n  domain: 3\n"), "--print-config"});
  EXPECT_EQ(nested.status, 2) << nested.output;
  EXPECT_TRUE(has(nested, "holds a map")) << nested.output;
  const CommandRun twice = ecompass(
      {"fusion", "--config", write("c9.yaml", "domain: 3\ndomain: 4\n"), "--print-config"});
  EXPECT_EQ(twice.status, 2) << twice.output;
  EXPECT_TRUE(has(twice, "given twice")) << twice.output;
}

TEST_F(ComponentConfig, TheShippedConfigFilesLoad) {
  for (const char* component : {"reader", "calibrator", "fusion"}) {
    const std::string file =
        std::string(ECOMPASS_SOURCE_DIR) + "/deploy/config/" + component + ".yaml";
    const CommandRun r = ecompass({component, "--config", file, "--print-config"});
    EXPECT_EQ(r.status, 0) << file << ": " << r.output;
  }
}

}  // namespace

// --print-config refuses, as the run would, what no single option's check sees: a filter name,
// two declinations, two sources, --speed on an unpaced log (they used to be printed as a config
// that the run then refused). A reader with no source still prints: a template to complete.
TEST_F(ComponentConfig, APrintoutNeverShowsAConfigTheRunRefuses) {
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"fusion", "--config", write("f1.yaml", "filter: bogus\n")},
       "--filter: expected kf, ekf or ukf, got 'bogus'"},
      {{"fusion", "--config", write("f2.yaml", "declination-deg: 3\nposition: [52, 13, 0]\n")},
       "--declination-deg and --position: give one"},
      {{"reader", "--config", write("r1.yaml", "sim: static\ncandump: x.log\n")},
       "give one source"},
      {{"reader", "--config", write("r2.yaml", "candump: x.log\nspeed: 5\n")},
       "--speed paces --sim or --candump with --pace"},
      {{"reader", "--config", write("r3.yaml", "sim: bogus\n")}, "--sim: unknown scenario"},
      {{"reader", "--config", write("r4.yaml", "sim: static\nsim-position: [95, 13]\n")},
       "--sim-position: latitude must be within -90..90"},
      {{"demo", "--config", write("d1.yaml", "position: [95, 13]\n")},
       "--position: latitude must be within -90..90"},
      {{"calibrator", "--config", write("c3.yaml", "security-identity: calibrator\n")},
       "--security-identity: has no effect without --security DIR"},
      {{"fusion", "--config", write("f4.yaml", "param: [mag_heading_noise_density=0]\n")},
       "--param: fusion parameter 'mag_heading_noise_density' must be > 0, not 0"},
      {{"fusion", "--param", "no_such=1"}, "--param: unknown fusion parameter 'no_such'"},
      {{"fusion", "--config", write("f5.yaml", "filter: ukf\nparam: [kf_tilt_noise_density=1]\n")},
       "'kf_tilt_noise_density' is read by the kf filter only, not by ukf"},
      {{"echo", "bogus", "--csv"}, "unknown topic 'bogus'; known: ecompass/calibrated/mag"},
      {{"echo", "rt/ecompass/gps", "--csv"}, "'rt/ecompass/gps' is no ROS 2 topic of ours"},
      // Sensor segments no writer of ours has (echo waited for them silently).
      {{"echo", "rt/ecompass//imu", "--csv"}, "'' is no sensor segment of ours"},
      {{"echo", "/ecompass/a b/imu", "--csv"}, "'a b' is no sensor segment of ours"},
      {{"echo", "rt/ecompass/../imu", "--csv"}, "'..' is no sensor segment of ours"},
      {{"echo", "rt/other/imu", "--csv"}, "our ROS 2 topics are under /ecompass/"},
      {{"echo", "/ecompass/imu", "--sensor-id", "imu0"},
       "--sensor-id does not apply to ROS 2 topics"},
  };
  for (const auto& [args, message] : cases) {
    for (const bool print : {true, false}) {
      auto argv = args;
      argv.push_back(print ? "--print-config" : "--duration");
      if (!print) argv.push_back("1");
      const CommandRun r = ecompass(argv);
      EXPECT_EQ(r.status, 2) << args[2] << (print ? " printed" : " run") << "\n" << r.output;
      EXPECT_TRUE(has(r, message)) << message << ": " << r.output;
      EXPECT_FALSE(has(r, "domain:")) << r.output;
    }
  }
  const CommandRun reader = ecompass({"reader", "--print-config"});
  EXPECT_EQ(reader.status, 0) << reader.output;
  const CommandRun run = ecompass({"reader", "--duration", "1"});
  EXPECT_EQ(run.status, 2) << run.output;
  EXPECT_TRUE(has(run, "give a source")) << run.output;
}

// A relative path in a config file is relative to the file's folder (it was relative to wherever
// the component was started: systemd starts it in /), and the printout shows where it points;
// on the command line a relative path stays relative to the working folder, and values that are
// not paths are kept as written.
TEST_F(ComponentConfig, ARelativePathInAFileIsRelativeToItsFolder) {
  std::filesystem::create_directories(dir_ + "/etc");
  const auto cfg = write("etc/reader.yaml",
                         "dbc: car.dbc\nmapping: ../can/car.yaml\nprofiles: /opt/p.xml\n"
                         "candump: logs/a.log\nsensor-id: front/left\n");
  const CommandRun r = ecompass({"reader", "--config", cfg, "--print-config"});
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_TRUE(has(r, "dbc: " + dir_ + "/etc/car.dbc")) << r.output;
  EXPECT_TRUE(has(r, "mapping: " + dir_ + "/can/car.yaml")) << r.output;
  EXPECT_TRUE(has(r, "profiles: /opt/p.xml")) << r.output;
  EXPECT_TRUE(has(r, "candump: " + dir_ + "/etc/logs/a.log")) << r.output;
  EXPECT_TRUE(has(r, "sensor-id: front/left")) << r.output;
  const auto cal = write("etc/calibrator.yaml", "state: st/{sensor}.json\n");
  const CommandRun c = ecompass({"calibrator", "--config", cal, "--print-config"});
  EXPECT_TRUE(has(c, "state: " + dir_ + "/etc/st/{sensor}.json")) << c.output;
  // On the command line relative to the working folder (the test's), and printed absolute, so
  // that the printout means the same saved anywhere.
  const CommandRun given =
      ecompass({"reader", "--config", cfg, "--dbc", "mine.dbc", "--print-config"});
  EXPECT_TRUE(has(given, "dbc: " + (std::filesystem::current_path() / "mine.dbc").string()))
      << given.output;
  const std::string relative_cfg = std::filesystem::relative(cfg).string();
  ASSERT_NE(relative_cfg.front(), '/');
  const CommandRun relative = ecompass({"reader", "--config", relative_cfg, "--print-config"});
  EXPECT_TRUE(has(relative, "dbc: " + std::filesystem::canonical(dir_).string() + "/etc/car.dbc"))
      << relative.output;
}

// The live fusion takes the estimator's parameters as `fuse` does, from a file too.
TEST_F(ComponentConfig, TheFusionTakesEstimatorParameters) {
  const auto cfg =
      write("fusion.yaml", "param: [mag_heading_noise_density=0.2, gyro_noise_density=0.01]\n");
  const CommandRun r = ecompass({"fusion", "--config", cfg, "--print-config"});
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_TRUE(has(r, "param: [mag_heading_noise_density=0.2, gyro_noise_density=0.01]"))
      << r.output;
  EXPECT_FALSE(has(r, "list-params")) << r.output;
  const CommandRun list = ecompass({"fusion", "--list-params"});
  EXPECT_EQ(list.status, 0) << list.output;
  EXPECT_TRUE(has(list, "mag_heading_noise_density")) << list.output;
}

TEST_F(ComponentConfig, AHomeFolderInAFileIsTheHomeFolder) {
  ecompass::test::ScopedEnv home("HOME");
  home.set(dir_ + "/home");
  const auto cfg = write("calibrator.yaml", "state: ~/cal/{sensor}.json\n");
  const CommandRun r = ecompass({"calibrator", "--config", cfg, "--print-config"});
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_TRUE(has(r, "state: " + dir_ + "/home/cal/{sensor}.json")) << r.output;
  const auto other = write("other.yaml", "state: ~bob/cal.json\n");
  const CommandRun user = ecompass({"calibrator", "--config", other, "--print-config"});
  EXPECT_EQ(user.status, 2) << user.output;
  EXPECT_TRUE(user.printed("only ~ and ~/ (the home folder) are expanded")) << user.output;
  home.unset();
  const auto tilde = write("tilde.yaml", "state: ~/cal.json\n");
  const CommandRun no_home = ecompass({"calibrator", "--config", tilde, "--print-config"});
  EXPECT_EQ(no_home.status, 2) << no_home.output;
  EXPECT_TRUE(no_home.printed("HOME is not set")) << no_home.output;
}
