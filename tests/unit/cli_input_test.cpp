// Hostile and unusual input to the offline commands (issue 14): time out of range or at epoch
// scale, options outside their range or NaN, outputs that cannot be written, the same file as
// input and output, and files built to hang or exhaust the reader. Each case is refused with a
// message naming what was wrong, and no previous output is replaced.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "atomic_file.hpp"
#include "child_process.hpp"
#include "csv_table.hpp"
#include "process.hpp"
#include "time_text.hpp"

namespace {

using ecompass::cli::format_seconds_ns;
using ecompass::cli::parse_seconds_ns;
using ecompass::test::CommandRun;

TEST(TimeText, ParsesDecimalSecondsExactly) {
  EXPECT_EQ(parse_seconds_ns("1700000000.123456789"), 1'700'000'000'123'456'789LL);
  EXPECT_EQ(parse_seconds_ns("0.5"), 500'000'000LL);
  EXPECT_EQ(parse_seconds_ns("+12"), 12'000'000'000LL);
  EXPECT_EQ(parse_seconds_ns("1.5e-3"), 1'500'000LL);
  EXPECT_EQ(parse_seconds_ns("1.7e9"), 1'700'000'000'000'000'000LL);
  EXPECT_EQ(parse_seconds_ns("0.0000000014"), 1LL);  // rounded to the nearest ns
  EXPECT_EQ(parse_seconds_ns("4102444800"), 4'102'444'800'000'000'000LL);
  for (const char* bad : {"", ".", "-1", "1e10", "4102444800.000000001", "nan", "inf", "0x10",
                          "1,5", "12a", "1e", "99999999999999999999999"}) {
    EXPECT_FALSE(parse_seconds_ns(bad).has_value()) << bad;
  }
  EXPECT_EQ(format_seconds_ns(1'700'000'000'000'000'001LL), "1700000000.000000001");
  EXPECT_EQ(parse_seconds_ns(format_seconds_ns(123'456'789LL)), 123'456'789LL);
}

class CliInput : public ::testing::Test {
 protected:
  std::string dir_ = ecompass::test::make_temp_dir("cli_input");
  std::string path(const std::string& name) const { return dir_ + "/" + name; }
  CommandRun ecompass(const std::vector<std::string>& args) const {
    return ecompass::test::run_ecompass(args, dir_);
  }
  std::string write(const std::string& name, const std::string& text) const {
    std::ofstream(path(name)) << text;
    return path(name);
  }
  static std::string read(const std::string& p) { return ecompass::test::read_text(p); }

  // A level, still sensor at 100 Hz, heading 30 deg, starting at `t0` ("0" or an epoch stamp).
  std::string still_csv(const std::string& name, long long t0_s, int rows) const {
    std::ostringstream out;
    out << "t_s,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z,mag_x,mag_y,mag_z\n";
    const double h = 30.0 * M_PI / 180.0, bh = 25.0, bz = 40.0;
    for (int i = 0; i < rows; ++i) {
      out << t0_s << "." << (i % 100 < 10 ? "0" : "") << (i % 100) << "0000000";
      out << ",0,0,-9.81,0,0,0," << bh * std::cos(h) << "," << -bh * std::sin(h) << "," << bz
          << "\n";
    }
    return write(name, out.str());
  }
};

TEST_F(CliInput, FuseKeepsEpochStampsExactAndAgreesWithRelativeTime) {
  // 1 s at 100 Hz: rows at t0 + i/100 (only the first second, so the text above is exact).
  const auto rel = still_csv("rel.csv", 0, 100);
  const auto abs = still_csv("abs.csv", 1'700'000'000, 100);
  ASSERT_EQ(ecompass({"fuse", "--input", rel, "--output", path("rel_out.csv")}).status, 0);
  const CommandRun r = ecompass({"fuse", "--input", abs, "--output", path("abs_out.csv")});
  ASSERT_EQ(r.status, 0) << r.output;
  const auto a = ecompass::cli::read_csv(path("abs_out.csv"));
  const auto b = ecompass::cli::read_csv(path("rel_out.csv"));
  ASSERT_TRUE(a && b) << a.error() << b.error();
  const auto& ta = a->times_ns.at("t_s");
  ASSERT_EQ(ta.size(), 100u);
  for (std::size_t i = 0; i < ta.size(); ++i) {
    EXPECT_EQ(ta[i], 1'700'000'000'000'000'000LL + static_cast<long long>(i) * 10'000'000LL) << i;
  }
  const auto& ha = a->column("heading_deg");
  const auto& hb = b->column("heading_deg");
  for (std::size_t i = 0; i < ha.size(); ++i) EXPECT_NEAR(ha[i], hb[i], 1e-6) << "row " << i;
  EXPECT_NEAR(ha.back(), 30.0, 1.0);
}

TEST_F(CliInput, FuseRefusesTimeOutOfRange) {
  std::string csv = read(still_csv("s.csv", 0, 20));
  const auto far = write("far.csv", csv.replace(csv.find("\n0.") + 1, 1, "10000000000"));
  const CommandRun r = ecompass({"fuse", "--input", far, "--output", path("o.csv")});
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_TRUE(r.printed("far.csv:2")) << r.output;
  EXPECT_TRUE(r.printed("column 't_s'")) << r.output;
  EXPECT_TRUE(r.printed("1970 to 2100")) << r.output;
  const auto neg =
      write("neg.csv", "t_s,acc_x,acc_y,acc_z,mag_x,mag_y,mag_z\n-1,0,0,-9.8,20,0,40\n");
  EXPECT_EQ(ecompass({"fuse", "--input", neg, "--output", path("o.csv")}).status, 1);
}

// The live fusion's bounds hold offline too: an accelerometer of 1e5 m/s^2 or a field in nT
// used to be fused into a plausible heading, exit 0.
TEST_F(CliInput, FuseRefusesValuesNoSensorReads) {
  const std::string text = read(still_csv("bounded.csv", 0, 50));
  const std::vector<std::tuple<std::string, std::string, std::string>> cases = {
      {",0,0,-9.81,", ",100000,0,-9.81,", "acc_x = 100000 is beyond +-2000 m/s^2"},
      {",0,0,0,", ",0,0,1000,", "gyr_z = 1000 is beyond +-100 rad/s"},
  };
  for (const auto& [from, to, message] : cases) {
    std::string bad = text;
    const std::size_t row5 = [&] {
      std::size_t at = 0;
      for (int line = 1; line < 6; ++line) at = bad.find('\n', at) + 1;
      return at;
    }();
    bad.replace(bad.find(from, row5), from.size(), to);
    const CommandRun r =
        ecompass({"fuse", "--input", write("bad.csv", bad), "--output", path("bad_out.csv")});
    EXPECT_EQ(r.status, 1) << r.output;
    EXPECT_TRUE(r.printed("bad.csv:6: " + message)) << r.output;
  }
}

// calibrate holds the same rules as fuse: rows out of time order (the heading uncertainty follows
// the readings in order: shuffled rows were rated 0.095 deg "good" for 0.8), and readings no
// sensor gives (an accelerometer cell of inf or 1e300 was taken, exit 0).
TEST_F(CliInput, CalibrateRefusesRowsOutOfOrderAndValuesNoSensorReads) {
  const std::string header = "t_s,acc_x,acc_y,acc_z,mag_x,mag_y,mag_z\n";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {header + "1.00,0,0,-9.8,20,0,40\n1.02,0,0,-9.8,21,0,40\n1.01,0,0,-9.8,22,0,40\n",
       "c.csv:4: time is not increasing (t_s 1.010000000 after 1.020000000"},
      {header + "1.00,0,0,-9.8,20,0,40\n1.00,0,0,-9.8,21,0,40\n",
       "c.csv:3: time is not increasing"},
      {header + "1.00,0,0,-9.8,20,0,40\n1.01,inf,0,-9.8,21,0,40\n",
       "c.csv:3: acc_x = inf is beyond +-2000 m/s^2"},
      {header + "1.00,0,0,-9.8,20,0,40\n1.01,0,1e300,-9.8,21,0,40\n",
       "c.csv:3: acc_y = 1e+300 is beyond +-2000 m/s^2"},
      {header + "1.00,0,0,-9.8,20,0,40\n1.01,0,0,-9.8,21,0,40000\n",
       "c.csv:3: mag_z = 40000 is beyond +-10000 uT"},
  };
  for (const auto& [csv, message] : cases) {
    const CommandRun r =
        ecompass({"calibrate", "--input", write("c.csv", csv), "--output", path("c.json")});
    EXPECT_EQ(r.status, 1) << csv << r.output;
    EXPECT_TRUE(r.printed(message)) << message << ": " << r.output;
    EXPECT_FALSE(std::filesystem::exists(path("c.json")));
  }
}

TEST_F(CliInput, FuseRefusesTimeStandingStill) {
  const auto csv = write("still.csv",
                         "t_s,acc_x,acc_y,acc_z,mag_x,mag_y,mag_z\n"
                         "1700000000.01,0,0,-9.8,20,0,40\n1700000000.01,0,0,-9.8,20,0,40\n");
  const CommandRun r = ecompass({"fuse", "--input", csv, "--output", path("o.csv")});
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_TRUE(r.printed("still.csv:3: time is not increasing")) << r.output;
}

TEST_F(CliInput, SimRefusesAStartTimeBeyondTheRangeAndKeepsNanoseconds) {
  const CommandRun far = ecompass({"sim", "--scenario", "static", "--duration", "1", "--output",
                                   path("f.log"), "--start-time", "1e10"});
  EXPECT_EQ(far.status, 2) << far.output;  // an option's value: a usage error (README)
  EXPECT_TRUE(far.printed("--start-time")) << far.output;
  const CommandRun end = ecompass({"sim", "--scenario", "static", "--duration", "10", "--output",
                                   path("e.log"), "--start-time", "4102444795"});
  EXPECT_EQ(end.status, 2) << end.output;
  EXPECT_TRUE(end.printed("after 2100-01-01")) << end.output;
  const CommandRun ok =
      ecompass({"sim", "--scenario", "static", "--duration", "1", "--output", path("ok.log"),
                "--truth", path("truth.csv"), "--start-time", "1700000000.123456789"});
  ASSERT_EQ(ok.status, 0) << ok.output;
  const auto truth = ecompass::cli::read_csv(path("truth.csv"), {{"t_s", "t_epoch_s"}});
  ASSERT_TRUE(truth) << truth.error();
  EXPECT_EQ(truth->times_ns.at("t_epoch_s").front(), 1'700'000'000'123'456'789LL);
}

// The topics' Stamp holds int32 seconds (as builtin_interfaces/Time): a simulated run past
// 2038-01-19T03:14:07Z used to be written with wrapped stamps that every subscriber refused.
TEST_F(CliInput, AReaderSimulationPast2038IsAUsageError) {
  const CommandRun r = ecompass({"reader", "--sim", "static", "--sim-start", "2147483000",
                                 "--sim-duration", "1000", "--loopback"});
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_TRUE(r.printed("--sim-start + --sim-duration")) << r.output;
  EXPECT_TRUE(r.printed("2038-01-19T03:14:07Z")) << r.output;
}

// Whole numbers: CLI11 reads "010" as octal and an unsigned "-1" as 2^64 - 1, so `--samples -1`
// ran unbounded, `--seed 010` was seed 8 and `--strength -5` the highest strength there is.
TEST_F(CliInput, WholeNumberOptionsAreDecimalAndInTheirRange) {
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"reader", "--samples", "-1", "--print-config"}, "--samples: '-1' is negative"},
      {{"reader", "--samples", "010", "--print-config"}, "--samples: '010' has a leading zero"},
      {{"reader", "--samples", "18446744073709551616", "--print-config"},
       "--samples: '18446744073709551616' does not fit in 64 bits"},
      {{"fusion", "--domain", "0x10", "--print-config"},
       "--domain: '0x10' is not a whole decimal number"},
      {{"fusion", "--strength", "-5", "--print-config"}, "--strength: '-5' is outside"},
      {{"sim", "--seed", "010", "--output", path("s.log")}, "--seed: '010' has a leading zero"},
  };
  for (const auto& [args, message] : cases) {
    const CommandRun r = ecompass(args);
    EXPECT_EQ(r.status, 2) << args[1] << " " << args[2] << "\n" << r.output;
    EXPECT_TRUE(r.printed(message)) << r.output;
  }
  const CommandRun zero = ecompass({"reader", "--samples", "0", "--print-config"});
  ASSERT_EQ(zero.status, 0) << zero.output;
  EXPECT_TRUE(zero.printed("samples: 0")) << zero.output;
}

// sim streams its log and truth into temporary files and renames them at the end: a run of a
// week used to be held in memory until the kernel killed it. A write that fails half-way (here:
// the file-size limit, with SIGXFSZ ignored so write() returns EFBIG) stops the run with an
// error naming the file, and leaves the previous outputs and no temporary files behind.
TEST_F(CliInput, ASimRunWhoseOutputCannotBeWrittenReplacesNothing) {
  write("run.log", "previous log\n");
  write("run.csv", "previous truth\n");
  struct rlimit old_limit {};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old_limit), 0);
  struct rlimit limit = old_limit;
  limit.rlim_cur = 1 << 20;  // the 60 s truth is about 5 MiB
  auto* old_handler = std::signal(SIGXFSZ, SIG_IGN);
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &limit), 0);
  const CommandRun r = ecompass({"sim", "--scenario", "tumble", "--duration", "60", "--output",
                                 path("run.log"), "--truth", path("run.csv")});
  setrlimit(RLIMIT_FSIZE, &old_limit);
  std::signal(SIGXFSZ, old_handler);
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_TRUE(r.printed("run.csv: write failed: File too large")) << r.output;
  EXPECT_EQ(read(path("run.log")), "previous log\n");
  EXPECT_EQ(read(path("run.csv")), "previous truth\n");
  for (const auto& entry : std::filesystem::directory_iterator(dir_))
    EXPECT_EQ(entry.path().filename().string().find(".tmp"), std::string::npos) << entry.path();

  const CommandRun ok = ecompass({"sim", "--scenario", "tumble", "--duration", "60", "--output",
                                  path("run.log"), "--truth", path("run.csv")});
  ASSERT_EQ(ok.status, 0) << ok.output;
  EXPECT_TRUE(ok.printed("12000 truth rows")) << ok.output;
  const std::string truth = read(path("run.csv"));
  EXPECT_GT(truth.size(), std::size_t{4} << 20);
  EXPECT_EQ(std::count(truth.begin(), truth.end(), '\n'), 12001);
}

// SIGTERM (or Ctrl-C) during a log's run: the run ends with an error, the previous outputs stay
// and the temporary files the run was streaming into are removed (they used to stay, hidden,
// at tens of MB each).
TEST_F(CliInput, AnInterruptedSimRunLeavesNoTemporaryFiles) {
  write("long.log", "previous log\n");
  ecompass::cli::ChildProcess sim({ecompass::test::bin("ecompass"), "sim", "--duration", "3600",
                                   "--output", path("long.log"), "--truth", path("long.csv")},
                                  path("sim.out"));
  const auto temporaries = [&] {
    int n = 0;
    for (const auto& entry : std::filesystem::directory_iterator(dir_))
      n += entry.path().filename().string().find(".tmp") != std::string::npos ? 1 : 0;
    return n;
  };
  for (int i = 0; i < 100 && temporaries() < 2; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ASSERT_EQ(temporaries(), 2) << "the run did not start streaming";
  const int status = sim.stop(std::chrono::seconds(10));
  EXPECT_EQ(status, 1) << sim.output();
  EXPECT_NE(sim.output().find("interrupted"), std::string::npos) << sim.output();
  EXPECT_EQ(temporaries(), 0);
  EXPECT_EQ(read(path("long.log")), "previous log\n");
  EXPECT_FALSE(std::filesystem::exists(path("long.csv")));
}

// Options that used to be accepted and do nothing are usage errors naming what they need.
TEST_F(CliInput, OptionsThatWouldDoNothingAreRefused) {
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"reader", "--sim", "static", "--filter", "123:7FF"}, "--filter requires --can"},
      {{"reader", "--sim", "static", "--pace"}, "--pace requires --candump"},
      // A bad filter is a usage error found as the options are read (it was exit 1, after the
      // participant was up), and --print-config refuses it.
      {{"reader", "--can", "vcan0", "--filter", "zzz", "--duration", "1"},
       "filter 1 ('zzz'): expected"},
      {{"reader", "--can", "vcan0", "--filter", "110:7FF,", "--print-config"}, "--filter"},
      {{"reader", "--candump", "x.log", "--pace", "--speed", "0"}, "--pace needs --speed > 0"},
      {{"reader", "--candump", "x.log", "--speed", "5"}, "--speed paces --sim or --candump"},
      {{"calibrator", "--calibration", "c.json", "--sensor-id", "a", "--reset"}, "excludes"},
      {{"calibrator", "--send", "reload", "--reset"}, "--reset excludes --send"},
      {{"fusion", "--id", std::string(65, 'x'), "--print-config"}, "--id: expected 1 to 64"},
      {{"fusion", "--sensor-id", std::string(33, 'x'), "--print-config"},
       "--sensor-id: expected 1 to 32"},
      {{"fusion", "--security-identity", "../x", "--print-config"}, "letters, digits or '_-'"},
      {{"fusion", "--security-identity", "x", "--duration", "1"},
       "no effect without --security"},                 // checked by the run: exit 2 too (it was 1)
      {{"status", "--duration", "3"}, "not expected"},  // status listens for --wait
      {{"status", "--samples", "3"}, "not expected"},
  };
  for (const auto& [args, message] : cases) {
    const CommandRun r = ecompass(args);
    EXPECT_EQ(r.status, 2) << args[1] << " " << args[2] << "\n" << r.output;
    EXPECT_TRUE(r.printed(message)) << message << ": " << r.output;
  }
}

// A calibrator --state that cannot hold a file per sensor is refused before anything is made,
// from the command line and from a config file alike: {sensor} in a folder (a restart would
// resume nothing, as saved states are found by listing one folder; the literal "{sensor}"
// folder used to be made), a device (/dev/null gave /dev/null-imu0) or a folder.
TEST_F(CliInput, AStatePathThatCannotHoldAFilePerSensorIsRefused) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {path("{sensor}/state.json"), "only in the file name"},
      {"/dev/null", "not a regular file"},
      {dir_, "not a regular file"},
      {dir_ + "/", "names a folder"},
      {"", "is empty"},
  };
  for (const auto& [state, message] : cases) {
    const CommandRun flag = ecompass({"calibrator", "--state", state, "--duration", "1"});
    EXPECT_EQ(flag.status, 2) << state << "\n" << flag.output;
    EXPECT_TRUE(flag.printed("--state")) << flag.output;
    EXPECT_TRUE(flag.printed(message)) << message << ": " << flag.output;
    const auto config = write("calibrator.yaml", "state: \"" + state + "\"\n");
    const CommandRun file = ecompass({"calibrator", "--config", config, "--duration", "1"});
    EXPECT_EQ(file.status, 2) << state << "\n" << file.output;
    EXPECT_TRUE(file.printed(message)) << message << ": " << file.output;
  }
  EXPECT_FALSE(std::filesystem::exists(path("{sensor}")));
}

// OutputFiles' streamed outputs: written piece by piece, in place only after commit(); dropped
// without commit() they leave neither the target nor a temporary file.
TEST_F(CliInput, StreamedOutputsAppearOnlyWhenCommitted) {
  {
    ecompass::cli::OutputFiles files;
    const auto a = files.stream(path("a.txt"));
    const auto b = files.stream(path("b.txt"));
    ASSERT_TRUE(a && b);
    ASSERT_TRUE(files.append(*a, "one,"));
    ASSERT_TRUE(files.append(*b, "two"));
    ASSERT_TRUE(files.append(*a, "three"));
    EXPECT_FALSE(std::ifstream(path("a.txt")).good());
    ASSERT_TRUE(files.commit());
  }
  EXPECT_EQ(read(path("a.txt")), "one,three");
  EXPECT_EQ(read(path("b.txt")), "two");
  {
    ecompass::cli::OutputFiles files;
    const auto a = files.stream(path("a.txt"));
    ASSERT_TRUE(a);
    ASSERT_TRUE(files.append(*a, "never committed"));
  }
  EXPECT_EQ(read(path("a.txt")), "one,three");
  for (const auto& entry : std::filesystem::directory_iterator(dir_))
    EXPECT_EQ(entry.path().filename().string().find(".tmp"), std::string::npos) << entry.path();
  ecompass::cli::OutputFiles files;
  const auto missing = files.stream(path("no/such/folder.txt"));
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().find("does not exist"), std::string::npos) << missing.error();
  EXPECT_FALSE(files.append(7, "x"));
}

// Two declinations: the model's at --position used to replace --declination-deg without a word.
TEST_F(CliInput, FusionRefusesADeclinationBesideAPosition) {
  const CommandRun r = ecompass({"fusion", "--position", "52", "13", "0", "--declination-deg", "3",
                                 "--loopback", "--duration", "0.1"});
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_TRUE(r.printed("--declination-deg and --position: give one")) << r.output;
}

TEST_F(CliInput, OptionsOutsideTheirRangeAreUsageErrors) {
  const std::vector<std::vector<std::string>> cases = {
      {"sim", "--output", path("a.log"), "--pitch-deg", "nan"},
      {"sim", "--output", path("a.log"), "--duration", "1e308"},
      {"sim", "--output", path("a.log"), "--accel-rate", "inf"},
      {"decode", "--input", path("x.log"), "--output", path("x.csv"), "--sensor-id", "4294967297"},
      {"decode", "--input", path("x.log"), "--output", path("x.csv"), "--window-ms", "1e300"},
      {"fusion", "--duration", "1e308", "--print-config"},
      {"reader", "--duration", "nan", "--print-config"},
  };
  for (const auto& args : cases) {
    const CommandRun r = ecompass(args);
    std::string line;
    for (const auto& a : args) line += a + " ";
    EXPECT_EQ(r.status, 2) << line << "\n" << r.output;
    EXPECT_TRUE(r.printed(args[args.size() - (args.back() == "--print-config" ? 3 : 2)]))
        << line << "\n"
        << r.output;
  }
  EXPECT_FALSE(std::ifstream(path("a.log")).good()) << "a refused run wrote its log";
}

TEST_F(CliInput, AFailedDecodeKeepsTheOldOutput) {
  write("keep.csv", "precious\n");
  write("empty.log", "(1700000000.000000) can0 7FF#00\n");
  const CommandRun r =
      ecompass({"decode", "--input", path("empty.log"), "--output", path("keep.csv")});
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_EQ(read(path("keep.csv")), "precious\n");
}

TEST_F(CliInput, AnOutputThatCannotBeWrittenReplacesNothing) {
  const auto in = still_csv("in.csv", 0, 100);
  write("out.csv", "precious\n");
  const CommandRun fuse = ecompass(
      {"fuse", "--input", in, "--output", path("out.csv"), "--plot", path("missing/dir/p.svg")});
  EXPECT_EQ(fuse.status, 1) << fuse.output;
  EXPECT_TRUE(fuse.printed("missing/dir")) << fuse.output;
  EXPECT_EQ(read(path("out.csv")), "precious\n");
  const CommandRun sim = ecompass({"sim", "--scenario", "static", "--duration", "1", "--output",
                                   path("s.log"), "--truth", path("missing/t.csv")});
  EXPECT_EQ(sim.status, 1) << sim.output;
  EXPECT_FALSE(std::ifstream(path("s.log")).good())
      << "the log was written though the truth was not";
}

TEST_F(CliInput, TheSameFileAsInputAndOutputIsRefused) {
  const auto in = still_csv("same.csv", 0, 50);
  const std::string before = read(in);
  const CommandRun r = ecompass({"fuse", "--input", in, "--output", in});
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_TRUE(r.printed("is the same file as --input")) << r.output;
  EXPECT_EQ(read(in), before);
  ASSERT_EQ(ecompass({"sim", "--scenario", "static", "--duration", "1", "--output", path("d.log")})
                .status,
            0);
  const std::string log = read(path("d.log"));
  const CommandRun d = ecompass({"decode", "--input", path("d.log"), "--output", path("d.log")});
  EXPECT_EQ(d.status, 1) << d.output;
  EXPECT_EQ(read(path("d.log")), log);
}

// Every command's options: an empty value, a value of more than 4096 bytes and a FLOAT written in
// another base are usage errors naming the option, and CLI11's own messages are cut short.
TEST_F(CliInput, EveryOptionRefusesEmptyHugeAndNonDecimalValues) {
  const auto in = still_csv("opts.csv", 0, 50);
  const std::string huge(5000, '7');
  struct Case {
    std::vector<std::string> args;
    std::string printed;
  };
  const std::vector<Case> cases = {
      {{"sim", "--start-time", "", "--output", path("a.log")}, "--start-time: an empty value"},
      {{"sim", "--hard-iron", "", "--output", path("a.log")}, "--hard-iron: an empty value"},
      {{"decode", "--input", in, "--output", path("d.csv"), "--interface", ""},
       "--interface: an empty value"},
      {{"fuse", "--input", in, "--output", path("o.csv"), "--declination-deg", "0x10"},
       "--declination-deg: '0x10' is not a decimal number"},
      {{"calibrate", "--input", in, "--output", path("c.json"), "--min-field-uT", "0x40"},
       "--min-field-uT: '0x40' is not a decimal number"},
      {{"sim", "--scenario", huge, "--output", path("a.log")}, "--scenario: a value of 5000 bytes"},
      {{"decode", "--input", in, "--output", path("d.csv"), huge}, "ecompass: "},
  };
  for (const auto& c : cases) {
    const CommandRun r = ecompass(c.args);
    EXPECT_EQ(r.status, 2) << c.args[0] << " " << c.args[1] << ": " << r.output.substr(0, 300);
    EXPECT_TRUE(r.printed(c.printed)) << r.output.substr(0, 300);
    EXPECT_LT(r.output.size(), 600u) << "a huge argument echoed: " << r.output.substr(0, 300);
  }
  EXPECT_FALSE(std::ifstream(path("o.csv")).good());
  // The same options with ordinary values still work.
  EXPECT_EQ(ecompass({"fuse", "--input", in, "--output", path("o.csv"), "--declination-deg", "16"})
                .status,
            0);
}

TEST_F(CliInput, AnOutputThatIsADeviceOrFifoIsRefusedAndALinkIsWrittenThrough) {
  const auto in = still_csv("in.csv", 0, 50);
  // A FIFO stands in for a device node (/dev/null, /dev/full): the atomic write's rename would
  // replace it with a regular file.
  ASSERT_EQ(::mkfifo(path("fifo").c_str(), 0644), 0);
  const CommandRun f = ecompass({"fuse", "--input", in, "--output", path("fifo")});
  EXPECT_EQ(f.status, 1) << f.output;
  EXPECT_TRUE(f.printed("is not a regular file")) << f.output;
  struct stat st {};
  ASSERT_EQ(::lstat(path("fifo").c_str(), &st), 0);
  EXPECT_TRUE(S_ISFIFO(st.st_mode)) << "the FIFO was replaced";
  // A pipe, as /dev/stdout is when piped (the link /proc/PID/fd/N reads "pipe:[...]"): refused
  // by what it is, not as a file that could not be created.
  int fds[2] = {-1, -1};
  ASSERT_EQ(::pipe(fds), 0);
  const std::string pipe_path =
      "/proc/" + std::to_string(::getpid()) + "/fd/" + std::to_string(fds[1]);
  const CommandRun p = ecompass({"fuse", "--input", in, "--output", pipe_path});
  ::close(fds[0]);
  ::close(fds[1]);
  EXPECT_EQ(p.status, 1) << p.output;
  EXPECT_TRUE(p.printed(pipe_path + ": exists and is not a regular file")) << p.output;
  // Through a link: the file it names gets the output, the link stays a link.
  write("target.csv", "old\n");
  ASSERT_EQ(::symlink(path("target.csv").c_str(), path("link.csv").c_str()), 0);
  const CommandRun l = ecompass({"fuse", "--input", in, "--output", path("link.csv")});
  EXPECT_EQ(l.status, 0) << l.output;
  ASSERT_EQ(::lstat(path("link.csv").c_str(), &st), 0);
  EXPECT_TRUE(S_ISLNK(st.st_mode)) << "the link was replaced by a file";
  EXPECT_EQ(read(path("target.csv")).rfind("t_s,heading_deg", 0), 0u);
  // An empty path is named as such (it was "rename failed"): a usage error, as every empty value.
  const CommandRun e = ecompass({"fuse", "--input", in, "--output", ""});
  EXPECT_EQ(e.status, 2) << e.output;
  EXPECT_TRUE(e.printed("--output: an empty value")) << e.output;
  // A link to a file not yet made is written through, as a shell's `>` does (it was refused);
  // one into a folder that does not exist is refused naming it, and the link stays.
  ASSERT_EQ(::symlink("new.csv", path("ahead.csv").c_str()), 0);
  const CommandRun a = ecompass({"fuse", "--input", in, "--output", path("ahead.csv")});
  EXPECT_EQ(a.status, 0) << a.output;
  EXPECT_EQ(read(path("new.csv")).rfind("t_s,heading_deg", 0), 0u);
  ASSERT_EQ(::lstat(path("ahead.csv").c_str(), &st), 0);
  EXPECT_TRUE(S_ISLNK(st.st_mode)) << "the link was replaced by a file";
  ASSERT_EQ(::symlink(path("nowhere/x.csv").c_str(), path("dangling.csv").c_str()), 0);
  const CommandRun g = ecompass({"fuse", "--input", in, "--output", path("dangling.csv")});
  EXPECT_EQ(g.status, 1) << g.output;
  EXPECT_TRUE(g.printed("a symbolic link to " + path("nowhere/x.csv") + ", whose folder " +
                        path("nowhere") + " does not exist"))
      << g.output;
  ASSERT_EQ(::lstat(path("dangling.csv").c_str(), &st), 0);
  EXPECT_TRUE(S_ISLNK(st.st_mode));
  ASSERT_EQ(::symlink("loop2.csv", path("loop1.csv").c_str()), 0);
  ASSERT_EQ(::symlink("loop1.csv", path("loop2.csv").c_str()), 0);
  const CommandRun loop = ecompass({"fuse", "--input", in, "--output", path("loop1.csv")});
  EXPECT_EQ(loop.status, 1) << loop.output;
  EXPECT_TRUE(loop.printed("a loop of links")) << loop.output;
}

// One file under two spellings is one output: `--output b.log --truth ./b.log` used to write
// both, the second replacing the first, with exit 0. And a relative link reached through a
// linked folder points where the kernel says (from the real folder), not where `dlink/..`
// reads as text.
TEST_F(CliInput, TwoSpellingsOfOneFileAreOneOutputAndLinksResolveAsTheKernelDoes) {
  const auto in = still_csv("in.csv", 0, 50);
  for (const auto& [output, second] : std::vector<std::pair<std::string, std::string>>{
           {path("b.log"), dir_ + "/./b.log"}, {path("c.log"), dir_ + "//c.log"}}) {
    const CommandRun sim = ecompass({"sim", "--scenario", "static", "--duration", "0.2", "--output",
                                     output, "--truth", second});
    EXPECT_EQ(sim.status, 1) << sim.output;
    EXPECT_TRUE(sim.printed("written twice by one command")) << sim.output;
    EXPECT_FALSE(std::filesystem::exists(output));
  }
  const CommandRun fuse =
      ecompass({"fuse", "--input", in, "--output", path("f.csv"), "--plot", dir_ + "/x/../f.csv"});
  EXPECT_NE(fuse.status, 0) << fuse.output;
  std::filesystem::create_directories(path("real/sub"));
  ASSERT_EQ(::symlink("real/sub", path("dlink").c_str()), 0);
  ASSERT_EQ(::symlink("../target.csv", path("real/sub/out.csv").c_str()), 0);
  const CommandRun linked = ecompass({"fuse", "--input", in, "--output", path("dlink/out.csv")});
  EXPECT_EQ(linked.status, 0) << linked.output;
  EXPECT_TRUE(std::filesystem::exists(path("real/target.csv")));
  EXPECT_FALSE(std::filesystem::exists(path("target.csv")));
}

TEST_F(CliInput, AFilterDrivenOutOfItsRangeFailsInsteadOfWritingEmptyRows) {
  const auto in = still_csv("in.csv", 0, 100);
  write("out.csv", "precious\n");
  const CommandRun r = ecompass(
      {"fuse", "--input", in, "--output", path("out.csv"), "--param", "gyro_noise_density=1e10"});
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_TRUE(r.printed("in.csv:")) << r.output;
  EXPECT_TRUE(r.printed("became non-finite")) << r.output;
  EXPECT_EQ(read(path("out.csv")), "precious\n");
}

TEST_F(CliInput, ASeedOutsideSixtyFourBitsIsRefusedNotWrapped) {
  for (const char* seed : {"-1", "18446744073709551616", "1e3", "0x10"}) {
    const CommandRun r = ecompass({"sim", "--scenario", "static", "--duration", "1", "--output",
                                   path("s.log"), "--seed", seed});
    EXPECT_EQ(r.status, 2) << seed << ": " << r.output;
    EXPECT_TRUE(r.printed("--seed")) << r.output;
  }
  const CommandRun ok = ecompass({"sim", "--scenario", "static", "--duration", "1", "--output",
                                  path("s.log"), "--seed", "18446744073709551615"});
  EXPECT_EQ(ok.status, 0) << ok.output;
  EXPECT_TRUE(ok.printed("seed 18446744073709551615")) << ok.output;
}

TEST_F(CliInput, ASpikeRowInACalibrationRecordingIsNamed) {
  // Readings all around a 45 uT sphere, one row 1000 uT: the fit used to come out "poor" (or
  // "nearly coplanar", or "field out of range", by the spike's size) without naming it.
  std::ostringstream out;
  out << "t_s,mag_x,mag_y,mag_z\n";
  for (int i = 0; i < 400; ++i) {
    const double z = -1.0 + 2.0 * (i + 0.5) / 400.0, a = i * 2.399963, r = std::sqrt(1 - z * z);
    const double x = i == 200 ? 1000.0 : 45.0 * r * std::cos(a) + 3.0;
    out << i * 0.01 << "," << x << "," << 45.0 * r * std::sin(a) << "," << 45.0 * z << "\n";
  }
  const auto in = write("spike.csv", out.str());
  const CommandRun c = ecompass({"calibrate", "--input", in, "--output", path("c.json")});
  EXPECT_EQ(c.status, 1) << c.output;
  EXPECT_TRUE(c.printed("spike.csv:202: |B| 1000 uT")) << c.output;
  EXPECT_FALSE(std::ifstream(path("c.json")).good());
}

TEST_F(CliInput, AFolderAsInputIsNamed) {
  for (const char* cmd : {"fuse", "calibrate"}) {
    const CommandRun r = ecompass({cmd, "--input", dir_, "--output", path("o.out")});
    EXPECT_EQ(r.status, 1) << r.output;
    EXPECT_TRUE(r.printed(dir_ + ": is a folder")) << cmd << ": " << r.output;
  }
}

TEST_F(CliInput, HostileCsvFilesAreRefusedQuickly) {
  std::string wide = "t_s", wider = "t_s";
  for (int i = 0; i < 2000; ++i) wide += ",c" + std::to_string(i);
  for (int i = 0; i < 200000; ++i) wider += ",c" + std::to_string(i);
  const CommandRun w =
      ecompass({"fuse", "--input", write("wide.csv", wide + "\n"), "--output", path("o.csv")});
  EXPECT_EQ(w.status, 1) << w.output;
  EXPECT_TRUE(w.printed("header has 2001 columns, more than the 1024")) << w.output.substr(0, 400);
  const CommandRun w2 =
      ecompass({"fuse", "--input", write("wider.csv", wider + "\n"), "--output", path("o.csv")});
  EXPECT_EQ(w2.status, 1) << w2.output;
  EXPECT_TRUE(w2.printed("wider.csv:1: line longer than")) << w2.output.substr(0, 400);
  const CommandRun z = ecompass({"fuse", "--input", "/dev/zero", "--output", path("o.csv")});
  EXPECT_EQ(z.status, 1) << z.output;
  EXPECT_TRUE(z.printed("line longer than")) << z.output;
}

TEST_F(CliInput, AByteOrderMarkBeforeTheHeaderIsSkipped) {
  const std::string csv = read(still_csv("plain.csv", 0, 100));
  const auto bom = write("bom.csv", "\xEF\xBB\xBF" + csv);
  const CommandRun r = ecompass({"fuse", "--input", bom, "--output", path("o.csv")});
  EXPECT_EQ(r.status, 0) << r.output;
}

}  // namespace
