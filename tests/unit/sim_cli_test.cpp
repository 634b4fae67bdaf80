// `ecompass sim` as a child process: the log and truth files it writes, their alignment,
// determinism, errors, and (when `ecompass decode` exists) the decoded CSV.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>

#include "csv_table.hpp"
#include "ecompass/transport/candump.hpp"
#include "process.hpp"

namespace {

using ecompass::test::ChildProcess;

struct ChildRun {
  int status = -1;
  std::string output;
};

ChildRun run_ecompass(const std::vector<std::string>& args, const std::string& dir) {
  std::vector<std::string> argv{ecompass::test::bin("ecompass")};
  argv.insert(argv.end(), args.begin(), args.end());
  const std::string out = dir + "/child_output.txt";
  ChildProcess child(argv, out);
  ChildRun r;
  r.status = child.wait_for(std::chrono::seconds(120)).value_or(-1);
  r.output = child.output();
  return r;
}

std::vector<ecompass::transport::CandumpRecord> read_log(const std::string& path,
                                                         std::size_t& malformed) {
  ecompass::transport::CandumpReader reader(path);
  EXPECT_TRUE(reader.ok()) << reader.open_error();
  std::vector<ecompass::transport::CandumpRecord> out;
  ecompass::transport::CandumpRecord r;
  while (reader.next(r)) out.push_back(r);
  malformed = reader.malformed();
  return out;
}

class SimCli : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = ecompass::test::make_temp_dir("sim_cli"); }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string path(const std::string& name) const { return dir_ + "/" + name; }
  std::string dir_;
};

TEST_F(SimCli, WritesLogAndAlignedTruth) {
  const ChildRun r =
      run_ecompass({"sim", "--scenario", "tumble", "--duration", "2", "--seed", "3", "--start-time",
                    "1765000000.5", "--output", path("a.log"), "--truth", path("a.csv")},
                   dir_);
  ASSERT_EQ(r.status, 0) << r.output;
  std::size_t malformed = 0;
  const auto records = read_log(path("a.log"), malformed);
  EXPECT_EQ(malformed, 0u);
  // 2 s: mag 100 Hz + accel 200 Hz + gyro 200 Hz, one classic frame per sample.
  ASSERT_EQ(records.size(), 1000u);
  std::set<std::int64_t> stamps;
  for (const auto& rec : records) {
    EXPECT_FALSE(rec.frame.fd);
    EXPECT_EQ(rec.frame.len, 8);
    stamps.insert(rec.frame.stamp_ns);
  }

  const auto truth = ecompass::cli::read_csv(path("a.csv"));
  ASSERT_TRUE(truth) << truth.error();
  const auto& t = *truth;
  EXPECT_EQ(t.missing({"t_s", "qw", "qx", "qy", "qz", "heading_deg", "pitch_deg", "roll_deg",
                       "field_n_ut", "field_e_ut", "field_d_ut", "true_acc_x", "true_gyr_z",
                       "true_mag_y"}),
            "");
  // One truth row per sample instant, at the frames' stamps (log stamps are microseconds).
  ASSERT_EQ(t.rows(), stamps.size());
  ASSERT_EQ(t.rows(), 400u);
  std::size_t i = 0;
  for (std::int64_t s : stamps) {
    EXPECT_NEAR(t.column("t_epoch_s")[i], static_cast<double>(s) * 1e-9, 1e-6) << i;
    EXPECT_NEAR(t.column("t_s")[i], static_cast<double>(s - *stamps.begin()) * 1e-9, 1e-6) << i;
    const double qn = std::hypot(std::hypot(t.column("qw")[i], t.column("qx")[i]),
                                 std::hypot(t.column("qy")[i], t.column("qz")[i]));
    EXPECT_NEAR(qn, 1.0, 1e-9);
    const double b = std::hypot(t.column("field_n_ut")[i],
                                std::hypot(t.column("field_e_ut")[i], t.column("field_d_ut")[i]));
    EXPECT_NEAR(b, 50.0, 1e-6);
    const double dip = std::asin(t.column("field_d_ut")[i] / b) * 180.0 / M_PI;
    EXPECT_NEAR(dip, 60.0, 1e-6);
    ++i;
  }
}

TEST_F(SimCli, SameSeedSameBytesOtherSeedDiffers) {
  for (const auto& [name, seed] :
       std::vector<std::pair<std::string, std::string>>{{"a", "5"}, {"b", "5"}, {"c", "6"}}) {
    const ChildRun r = run_ecompass({"sim", "--scenario", "drive", "--duration", "1", "--seed",
                                     seed, "--output", path(name + ".log"), "--quiet"},
                                    dir_);
    ASSERT_EQ(r.status, 0) << r.output;
  }
  const std::string a = ecompass::test::read_text(path("a.log"));
  EXPECT_FALSE(a.empty());
  EXPECT_EQ(a, ecompass::test::read_text(path("b.log")));
  EXPECT_NE(a, ecompass::test::read_text(path("c.log")));
}

TEST_F(SimCli, FdVariantSendsOneFrameWithAllSensors) {
  const ChildRun r = run_ecompass(
      {"sim", "--scenario", "turntable", "--duration", "1", "--fd", "--output", path("fd.log"),
       "--field-ut", "40", "--dip-deg", "-30", "--truth", path("fd.csv")},
      dir_);
  ASSERT_EQ(r.status, 0) << r.output;
  std::size_t malformed = 0;
  const auto records = read_log(path("fd.log"), malformed);
  ASSERT_EQ(records.size(), 200u);
  for (const auto& rec : records) {
    ASSERT_TRUE(rec.frame.fd);
    ASSERT_TRUE(rec.frame.extended);
    ASSERT_EQ(rec.frame.len, 64);
  }
  const auto truth = ecompass::cli::read_csv(path("fd.csv"));
  ASSERT_TRUE(truth) << truth.error();
  EXPECT_NEAR(truth->column("field_d_ut")[0], -20.0, 1e-9);  // 40 sin(-30 deg)
}

TEST_F(SimCli, PositionTakesTheFieldFromTheWorldMagneticModel) {
  ChildRun r = run_ecompass(
      {"sim", "--scenario", "static", "--duration", "0.5", "--position", "48.14,11.58,520",
       "--year", "2026.5", "--output", path("w.log"), "--truth", path("w.csv")},
      dir_);
  ASSERT_EQ(r.status, 0) << r.output;
  const auto truth = ecompass::cli::read_csv(path("w.csv"));
  ASSERT_TRUE(truth) << truth.error();
  const double n = truth->column("field_n_ut")[0], e = truth->column("field_e_ut")[0],
               d = truth->column("field_d_ut")[0];
  const double total = std::sqrt(n * n + e * e + d * d);
  // Munich: about 48 uT, dip about 64 deg, declination a few deg east (WMM2025 maps).
  EXPECT_GT(total, 45.0);
  EXPECT_LT(total, 52.0);
  EXPECT_NEAR(std::asin(d / total) * 180.0 / M_PI, 64.0, 3.0);
  EXPECT_NEAR(std::atan2(e, n) * 180.0 / M_PI, 4.0, 3.0);
  r = run_ecompass({"sim", "--position", "48,11", "--dip-deg", "60", "--output", path("x.log")},
                   dir_);
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.output.find("--position"), std::string::npos) << r.output;
}

// One syntax for a position everywhere: LAT LON [HEIGHT_M] as separate words or joined by
// commas (sim took only the comma form, the others only words).
TEST_F(SimCli, EveryCommandTakesAPositionWithSpacesOrCommas) {
  const auto field_of = [&](std::vector<std::string> position, const std::string& name) {
    std::vector<std::string> args = {"sim",
                                     "--scenario",
                                     "static",
                                     "--duration",
                                     "0.2",
                                     "--year",
                                     "2026.5",
                                     "--output",
                                     path(name + ".log"),
                                     "--truth",
                                     path(name + ".csv"),
                                     "--position"};
    args.insert(args.end(), position.begin(), position.end());
    const ChildRun r = run_ecompass(args, dir_);
    EXPECT_EQ(r.status, 0) << r.output;
    const auto truth = ecompass::cli::read_csv(path(name + ".csv"));
    return truth ? truth->column("field_e_ut")[0] : 0.0;
  };
  const double words = field_of({"48.14", "11.58", "520"}, "words");
  EXPECT_NE(words, 0.0);
  EXPECT_EQ(field_of({"48.14,11.58,520"}, "commas"), words);
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"fusion", "--position", "52.5,13.4,34"},
        {"fusion", "--position", "52.5", "13.4", "34"},
        {"reader", "--sim", "static", "--sim-position", "52.5,13.4,34"},
        {"demo", "--position", "52.5,13.4,34"}}) {
    auto argv = args;
    argv.push_back("--print-config");
    const ChildRun r = run_ecompass(argv, dir_);
    EXPECT_EQ(r.status, 0) << args[0] << ": " << r.output;
    EXPECT_NE(r.output.find("position: [52.5, 13.4, 34]"), std::string::npos) << r.output;
  }
}

// CLI11's own comma splitting drops an empty item: "52.5,,13.4" (a longitude left out) was read
// as latitude 52.5, longitude 13.4, exit 0.
TEST_F(SimCli, APositionWithAnItemLeftOutIsRefused) {
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"sim", "--scenario", "static", "--duration", "0.2", "--output", path("a.log"), "--position",
        "52.5,,13.4"},
       "an empty item in '52.5,,13.4'"},
      {{"sim", "--scenario", "static", "--duration", "0.2", "--output", path("a.log"), "--position",
        "52.5,13.4,"},
       "an empty item"},
      {{"sim", "--scenario", "static", "--duration", "0.2", "--output", path("a.log"), "--position",
        "52.5"},
       "2 or 3 values, got 1"},
      {{"sim", "--scenario", "static", "--duration", "0.2", "--output", path("a.log"), "--position",
        "52.5,13.4", "34", "7"},
       "2 or 3 values, got 4"},
      {{"sim", "--scenario", "static", "--duration", "0.2", "--output", path("a.log"), "--position",
        "52.5,nan"},
       "'nan' is not a finite number"},
      {{"fusion", "--position", "52.5,13.4", "--print-config"}, "3 values, got 2"},
      {{"reader", "--sim", "static", "--sim-position", ",52.5,13.4", "--print-config"},
       "an empty item"},
      {{"demo", "--position", "52.5,,13.4", "--print-config"}, "an empty item"},
      // --print-config refuses what the run would.
      {{"demo", "--position", "95,0", "--print-config"}, "latitude must be within"},
      {{"demo", "--filter", "bogus", "--print-config"}, "bogus not in {kf,ekf,ukf}"},
  };
  for (const auto& [args, message] : cases) {
    const ChildRun r = run_ecompass(args, dir_);
    EXPECT_EQ(r.status, 2) << args.back() << ": " << r.output;
    EXPECT_NE(r.output.find(message), std::string::npos) << message << ": " << r.output;
  }
  EXPECT_FALSE(std::filesystem::exists(path("a.log")));
  // In a config file, as a list or as one text.
  std::ofstream(path("fusion.yaml")) << "position: \"52.5,,13.4,34\"\n";
  const ChildRun file =
      run_ecompass({"fusion", "--config", path("fusion.yaml"), "--print-config"}, dir_);
  EXPECT_EQ(file.status, 2) << file.output;
  EXPECT_NE(file.output.find("an empty item"), std::string::npos) << file.output;
  std::ofstream(path("ok.yaml")) << "position: \"52.5,13.4,34\"\n";
  const ChildRun ok = run_ecompass({"fusion", "--config", path("ok.yaml"), "--print-config"}, dir_);
  EXPECT_EQ(ok.status, 0) << ok.output;
  EXPECT_NE(ok.output.find("position: [52.5, 13.4, 34]"), std::string::npos) << ok.output;
}

TEST_F(SimCli, DisturbanceShowsInTruthAndMeasurements) {
  const ChildRun r =
      run_ecompass({"sim", "--scenario", "static", "--duration", "3", "--output", path("m.log"),
                    "--truth", path("m.csv"), "--disturbance", "1,1,0,15,0", "--ideal"},
                   dir_);
  ASSERT_EQ(r.status, 0) << r.output;
  const auto truth = ecompass::cli::read_csv(path("m.csv"));
  ASSERT_TRUE(truth) << truth.error();
  const auto& t = *truth;
  double peak = 0.0;
  for (std::size_t i = 0; i < t.rows(); ++i) {
    const double ts = t.column("t_s")[i], de = t.column("dist_e_ut")[i];
    if (ts <= 1.0 || ts >= 2.0) {
      EXPECT_NEAR(de, 0.0, 1e-9) << ts;
    }
    peak = std::max(peak, de);
    // Level at heading 0: the body y axis is east, so the ideal magnetometer sees it.
    EXPECT_NEAR(t.column("true_mag_y")[i], t.column("field_e_ut")[i] + de, 1e-9);
  }
  EXPECT_NEAR(peak, 15.0, 1e-6);
}

TEST_F(SimCli, VehicleScenarioBrakesAndPassesATruck) {
  // `--scenario vehicle`: the truth carries the scenario's own iron (the truck alongside from
  // 15.5 s for 5 s, 8.6 uT at its middle) and its braking (0.6 g from 26.7 s for 3 s).
  const ChildRun r = run_ecompass({"sim", "--scenario", "vehicle", "--duration", "30", "--output",
                                   path("v.log"), "--truth", path("v.csv")},
                                  dir_);
  ASSERT_EQ(r.status, 0) << r.output;
  const auto truth = ecompass::cli::read_csv(path("v.csv"));
  ASSERT_TRUE(truth) << truth.error();
  const auto& t = *truth;
  double peak_disturbance = 0.0, peak_decel = 0.0;
  for (std::size_t i = 0; i < t.rows(); ++i) {
    const Eigen::Vector3d d(t.column("dist_n_ut")[i], t.column("dist_e_ut")[i],
                            t.column("dist_d_ut")[i]);
    peak_disturbance = std::max(peak_disturbance, d.norm());
    if (t.column("t_s")[i] < 15.0) {
      EXPECT_NEAR(d.norm(), 0.0, 1e-9);
    }
    // Driving straight: braking shows as a negative forward specific force.
    peak_decel = std::max(peak_decel, -t.column("true_acc_x")[i]);
  }
  EXPECT_NEAR(peak_disturbance, std::sqrt(9.0 + 49.0 + 16.0), 0.01);
  EXPECT_NEAR(peak_decel / 9.80665, 0.6, 0.06);
}

TEST_F(SimCli, BadArgumentsFailWithAMessage) {
  ChildRun r = run_ecompass({"sim", "--scenario", "spin", "--output", path("x.log")}, dir_);
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.output.find("spin"), std::string::npos) << r.output;
  r = run_ecompass({"sim", "--scenario", "tumble"}, dir_);  // neither --output nor --can
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.output.find("--output"), std::string::npos) << r.output;
  r = run_ecompass({"sim", "--hard-iron", "1,2", "--output", path("x.log")}, dir_);
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.output.find("--hard-iron"), std::string::npos) << r.output;
  r = run_ecompass({"sim", "--fd", "--mag-rate", "100", "--output", path("x.log")}, dir_);
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.output.find("rates must be equal"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(path("x.log")));
}

// Options that would change nothing, numbers written in another base, and arguments too long to
// echo are usage errors naming the option (exit 2), not runs that quietly differ from the request.
TEST_F(SimCli, OptionsThatWouldBeIgnoredOrMisreadAreRefused) {
  const std::string out = path("y.log");
  ChildRun r = run_ecompass({"sim", "--year", "2030", "--output", out}, dir_);
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("--year"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--position"), std::string::npos) << r.output;
  r = run_ecompass({"sim", "--duration", "10", "--disturbance", "10,1,0,0,20", "--output", out},
                   dir_);
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("end of the run"), std::string::npos) << r.output;
  r = run_ecompass({"sim", "--hard-iron", "0x10,0,0", "--output", out}, dir_);
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("'0x10' is not a decimal number"), std::string::npos) << r.output;
  const std::string huge(300, '9');
  r = run_ecompass({"sim", "--hard-iron", huge + ",0,0", "--output", out}, dir_);
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("--hard-iron"), std::string::npos) << r.output;
  EXPECT_LT(r.output.size(), 200u) << "the 300-digit argument is echoed whole: " << r.output;
  EXPECT_FALSE(std::filesystem::exists(out));
  // A disturbance inside the run is still taken.
  r = run_ecompass({"sim", "--duration", "10", "--disturbance", "9,1,0,0,20", "--output", out},
                   dir_);
  EXPECT_EQ(r.status, 0) << r.output;
}

TEST_F(SimCli, DecodeOfTheLogGivesOneRowPerInstant) {
  if (run_ecompass({"decode", "--help"}, dir_).status != 0) {
    GTEST_SKIP() << "`ecompass decode` is not built into this binary yet";
  }
  ChildRun r = run_ecompass({"sim", "--scenario", "demo", "--duration", "3", "--seed", "9",
                             "--output", path("d.log"), "--truth", path("d_truth.csv")},
                            dir_);
  ASSERT_EQ(r.status, 0) << r.output;
  r = run_ecompass({"decode", "--input", path("d.log"), "--output", path("d.csv")}, dir_);
  ASSERT_EQ(r.status, 0) << r.output;
  const auto decoded = ecompass::cli::read_csv(path("d.csv"));
  ASSERT_TRUE(decoded) << decoded.error();
  const auto truth = ecompass::cli::read_csv(path("d_truth.csv"));
  ASSERT_TRUE(truth) << truth.error();
  const auto& d = *decoded;
  EXPECT_EQ(d.missing({"t_s", "acc_x", "acc_y", "acc_z", "gyr_x", "gyr_y", "gyr_z", "mag_x",
                       "mag_y", "mag_z"}),
            "");
  ASSERT_EQ(d.rows(), truth->rows());
  // Rows line up with the truth: both count t_s from the first frame.
  std::size_t mag_rows = 0;
  for (std::size_t i = 0; i < d.rows(); ++i) {
    EXPECT_NEAR(d.column("t_s")[i], truth->column("t_s")[i], 1e-6) << i;
    if (!std::isnan(d.column("mag_x")[i])) ++mag_rows;
    // Level-ish, slow start: accelerometer close to the true specific force (noise, bias).
    EXPECT_NEAR(d.column("acc_z")[i], truth->column("true_acc_z")[i], 0.5) << i;
  }
  EXPECT_EQ(mag_rows, d.rows() / 2);  // mag at 100 Hz, accel/gyro at 200 Hz
}

}  // namespace

TEST_F(SimCli, ValuesBeyondTheDbcRangeAreSentSaturatedAndSaid) {
  // The reference DBC's magnetometer spans +-1638.35 uT: a 5000 uT hard iron saturates every
  // x reading. The run still writes the log (a saturating sensor), and says so.
  ChildRun r = run_ecompass({"sim", "--scenario", "static", "--duration", "1", "--hard-iron",
                             "5000,0,0", "--output", path("hi.log")},
                            dir_);
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("100 sensor values lay beyond their DBC signal's range"),
            std::string::npos)
      << r.output;
  r = run_ecompass({"sim", "--scenario", "tumble", "--duration", "1", "--output", path("ok.log")},
                   dir_);
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_EQ(r.output.find("beyond their DBC signal's range"), std::string::npos) << r.output;
}
