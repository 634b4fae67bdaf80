// `--config FILE.yaml` through the real `ecompass` command, live: components started from a
// config file really run on the file's domain, sensor and id (it used to be parsed and ignored),
// and a subscriber on that domain sees them. Runs confined (private namespace, loopback).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "process.hpp"
#include "scoped_env.hpp"

namespace {
using ecompass::test::ChildProcess;
using ecompass::test::read_text;
using namespace std::chrono_literals;

class ConfigFile : public ecompass::test::ProcessTest {
 protected:
  std::string write(const std::string& name, const std::string& text) const {
    std::ofstream(path(name)) << text;
    return path(name);
  }
};

TEST_F(ConfigFile, ComponentsRunOnTheDomainSensorAndIdOfTheirFile) {
  // The test wrapper picks a random domain through ECOMPASS_DOMAIN, which overrides every
  // component's domain; this test is about the file's domain, and its namespace is private anyway.
  ecompass::test::ScopedEnv domain("ECOMPASS_DOMAIN");
  domain.unset();
  const auto reader_cfg = write("reader.yaml",
                                "sim: static\nsim-duration: 30\nspeed: 1\nwait-subscribers: 0\n"
                                "domain: 7\nsensor-id: fromfile\nid: reader-from-file\n");
  const auto fusion_cfg = write("fusion.yaml",
                                "domain: 7\nsensor-id: fromfile\nid: fusion-from-file\n"
                                "filter: kf\nstrength: 77\n");
  ChildProcess fusion(cmd({"fusion", "--config", fusion_cfg, "--duration", "25"}),
                      path("fusion.txt"));
  ChildProcess reader(cmd({"reader", "--config", reader_cfg, "--duration", "25"}),
                      path("reader.txt"));
  // Raw samples of the file's sensor on the file's domain.
  ChildProcess echo(
      cmd({"echo", "raw/accel", "--domain", "7", "--csv", "--samples", "5", "--duration", "20"}),
      path("echo.txt"));
  ASSERT_EQ(echo.wait_for(30s).value_or(-1), 0) << echo.output() << "\n--- reader:\n"
                                                << reader.output();
  EXPECT_GE(ecompass::test::count_occurrences(echo.output(), "\nfromfile,"), 5u) << echo.output();
  // Both components announce themselves under the file's ids on domain 7, nothing on domain 0.
  ChildProcess status(cmd({"status", "--domain", "7", "--wait", "4"}), path("status.txt"));
  ASSERT_EQ(status.wait_for(30s).value_or(-1), 0) << status.output();
  EXPECT_NE(status.output().find("reader-from-file"), std::string::npos) << status.output();
  EXPECT_NE(status.output().find("fusion-from-file"), std::string::npos) << status.output();
  ChildProcess other(cmd({"status", "--domain", "0", "--wait", "3"}), path("status0.txt"));
  other.wait_for(30s);
  EXPECT_EQ(other.output().find("from-file"), std::string::npos) << other.output();
}

}  // namespace

namespace {

// ECOMPASS_DOMAIN replaces the default domain, not one the user chose: it used to override an
// explicit --domain (and a config file's) without a word, while --print-config showed the option.
TEST_F(ConfigFile, AGivenDomainWinsOverTheEnvironmentsWithAWarning) {
  ecompass::test::ScopedEnv domain("ECOMPASS_DOMAIN");
  domain.set("9");
  ChildProcess given(cmd({"fusion", "--domain", "7", "--duration", "1"}), path("given.txt"));
  ASSERT_EQ(given.wait_for(60s).value_or(-1), 0) << given.output();
  EXPECT_NE(given.output().find("on domain 7"), std::string::npos) << given.output();
  EXPECT_NE(given.output().find("ECOMPASS_DOMAIN=9 not used"), std::string::npos) << given.output();
  const auto cfg = write("d.yaml", "domain: 6\n");
  ChildProcess filed(cmd({"fusion", "--config", cfg, "--duration", "1"}), path("filed.txt"));
  ASSERT_EQ(filed.wait_for(60s).value_or(-1), 0) << filed.output();
  EXPECT_NE(filed.output().find("on domain 6"), std::string::npos) << filed.output();
  ChildProcess unset(cmd({"fusion", "--duration", "1"}), path("unset.txt"));
  ASSERT_EQ(unset.wait_for(60s).value_or(-1), 0) << unset.output();
  EXPECT_NE(unset.output().find("on domain 9"), std::string::npos) << unset.output();
  EXPECT_EQ(unset.output().find("not used"), std::string::npos) << unset.output();
}

// Near the magnetic pole the model's declination means little (WMM's blackout zone, horizontal
// field below 2000 nT): said at start, where it used to be reported as any other.
TEST_F(ConfigFile, APositionInTheModelsBlackoutZoneIsWarnedAbout) {
  ChildProcess pole(cmd({"fusion", "--position", "86", "140", "0", "--duration", "0.5"}),
                    path("pole.txt"));
  ASSERT_EQ(pole.wait_for(60s).value_or(-1), 0) << pole.output();
  EXPECT_NE(pole.output().find("in the model's blackout zone"), std::string::npos) << pole.output();
  ChildProcess berlin(cmd({"fusion", "--position", "52.5", "13.4", "34", "--duration", "0.5"}),
                      path("berlin.txt"));
  ASSERT_EQ(berlin.wait_for(60s).value_or(-1), 0) << berlin.output();
  EXPECT_EQ(berlin.output().find("zone"), std::string::npos) << berlin.output();
}

// The default --id is "<kind>-<host>-<pid>": with a host name of 63 characters (Linux allows 64)
// it exceeded the IDL's 64 and every component refused to start, naming an --id never given.
TEST_F(ConfigFile, TheDefaultIdFitsWhateverTheHostName) {
  if (geteuid() != 0 || std::system("/usr/bin/unshare --uts true 2>/dev/null") != 0)
    GTEST_SKIP() << "needs root and unshare --uts to give a process its own host name";
  const std::string host(63, 'h');
  const auto argv = cmd({"fusion", "--duration", "0.5"});
  std::string line;
  for (const auto& a : argv) line += " '" + a + "'";
  ChildProcess fusion(
      {"/usr/bin/unshare", "--uts", "sh", "-c", "hostname " + host + " && exec" + line},
      path("fusion.txt"));
  ASSERT_EQ(fusion.wait_for(60s).value_or(-1), 0) << fusion.output();
  EXPECT_EQ(fusion.output().find("--id"), std::string::npos) << fusion.output();
  EXPECT_NE(fusion.output().find("stopped"), std::string::npos) << fusion.output();
}

// `cmake --install` puts the binary and its data under one prefix, and the installed binary reads
// the installed data (the World Magnetic Model, the reference module's CAN description, the
// QoS profiles), not the source tree it was built from: here a marked copy of the model, and the
// installed example config run as shipped but for the sources.
TEST_F(ConfigFile, AnInstalledBinaryReadsTheDataInstalledBesideIt) {
  const std::string build = std::filesystem::path(ECOMPASS_BIN_DIR).parent_path().string();
  const std::string prefix = path("prefix");
  ChildProcess install({"/usr/bin/cmake", "--install", build, "--prefix", prefix},
                       path("install.txt"));
  ASSERT_EQ(install.wait_for(120s).value_or(-1), 0) << install.output();
  const std::string share = prefix + "/share/ecompass";
  for (const char* f :
       {"/can/ecompass_module_classic.dbc", "/can/ecompass_module_fd.yaml", "/wmm/wmm2025.wmm",
        "/wmm/wmm2025.wmm.cof", "/profiles/ecompass_profiles.xml", "/config/reader.yaml",
        "/systemd/ecompass-fusion.service"})
    EXPECT_TRUE(std::filesystem::exists(share + f)) << f;
  std::string model = read_text(share + "/wmm/wmm2025.wmm");
  const std::string from = "World Magnetic Model 2025, NOAA NCEI / BGS\n";
  ASSERT_NE(model.find(from), std::string::npos);
  model.replace(model.find(from), from.size(), "the installed copy\n");
  std::ofstream(share + "/wmm/wmm2025.wmm") << model;
  const std::string ecompass = prefix + "/bin/ecompass";
  ChildProcess fusion({ecompass, "fusion", "--position", "52.5,13.4,34", "--duration", "0.5"},
                      path("fusion.txt"));
  ASSERT_EQ(fusion.wait_for(60s).value_or(-1), 0) << fusion.output();
  EXPECT_NE(fusion.output().find("from the installed copy"), std::string::npos) << fusion.output();
  // The shipped reader config names no CAN description: the installed reference module's.
  std::string shipped = read_text(share + "/config/reader.yaml");
  ASSERT_NE(shipped.find("\ncan: can0\n"), std::string::npos) << shipped;
  shipped.replace(shipped.find("\ncan: can0\n"), 11, "\n");  // the simulator instead of a bus
  std::ofstream(path("reader.yaml")) << shipped << "sim: static\nsim-duration: 1\nspeed: 0\n";
  ChildProcess reader(
      {ecompass, "reader", "--config", path("reader.yaml"), "--wait-subscribers", "0"},
      path("reader.txt"));
  ASSERT_EQ(reader.wait_for(60s).value_or(-1), 0) << reader.output();
  EXPECT_NE(reader.output().find(share + "/can/ecompass_module_classic.dbc"), std::string::npos)
      << reader.output();
}

// reader --sim encodes its frames by the description it decodes them with: --dbc/--mapping of
// an FD module (the simulator used to send the reference classic frames, all unknown ids, exit
// 0), and --fd alone with the rates `sim --fd` takes (the magnetometer at the accelerometer's;
// it failed on 100 vs 200 Hz without naming an option).
TEST_F(ConfigFile, TheReaderSimulatesTheModuleItDecodes) {
  const std::string can = std::string(ECOMPASS_SOURCE_DIR) + "/deploy/can/";
  for (const std::vector<std::string>& module :
       {std::vector<std::string>{"--fd"},
        {"--dbc", can + "ecompass_module_fd.dbc", "--mapping", can + "ecompass_module_fd.yaml",
         "--mag-rate", "200"}}) {
    auto args = cmd({"reader", "--sim", "static", "--sim-duration", "2", "--speed", "0",
                     "--wait-subscribers", "0"});
    args.insert(args.end(), module.begin(), module.end());
    ChildProcess reader(args, path("reader.txt"));
    ASSERT_EQ(reader.wait_for(60s).value_or(-1), 0) << reader.output();
    EXPECT_NE(reader.output().find("400 frames, 1200 samples published, 0 rejected, 0 unknown ids"),
              std::string::npos)
        << reader.output();
  }
}

TEST_F(ConfigFile, AMalformedProfilesFileIsNamedWithItsLine) {
  const auto xml =
      write("bad.xml",
            "<?xml version=\"1.0\"?>\n<dds>\n  <profiles>\n    <oops>\n  </profiles>\n</dds>\n");
  ChildProcess echo(cmd({"echo", "heading", "--profiles", xml, "--duration", "2"}),
                    path("echo.txt"));
  EXPECT_EQ(echo.wait_for(30s).value_or(-1), 1) << echo.output();
  // tinyxml2 names the element left open (line 4), not Fast DDS's bare "Error opening".
  EXPECT_NE(echo.output().find("bad.xml: line 4"), std::string::npos) << echo.output();
  EXPECT_NE(echo.output().find("oops"), std::string::npos) << echo.output();
}

// A calibrator of every sensor keeps a state file per sensor (state.json -> state-imu0.json).
// A state.json saved by a calibrator of one sensor is then not read: said at start, where the
// calibrator used to start clean beside it without a word.
TEST_F(ConfigFile, AStateFileOfOneSensorNotReadByACalibratorOfAllIsWarnedAbout) {
  const auto state = write("state.json", "{}\n");
  ChildProcess all(cmd({"calibrator", "--state", state, "--duration", "0.5"}), path("all.txt"));
  ASSERT_EQ(all.wait_for(60s).value_or(-1), 0) << all.output();
  EXPECT_NE(all.output().find(state + " is not read: serving every sensor, the state files are " +
                              path("state-{sensor}.json")),
            std::string::npos)
      << all.output();
  ChildProcess one(
      cmd({"calibrator", "--state", state, "--sensor-id", "imu0", "--duration", "0.5"}),
      path("one.txt"));
  one.wait_for(60s);
  EXPECT_EQ(one.output().find("is not read"), std::string::npos) << one.output();
}

}  // namespace
