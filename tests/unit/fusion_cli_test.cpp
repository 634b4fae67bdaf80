// `ecompass fuse` as a child process: one output row per input row, default filter by columns,
// NaN samples predicted over and flagged, declination, calibration, plot, and bad input errors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "atomic_file.hpp"
#include "csv_table.hpp"
#include "ecompass/fusion/heading_flags.hpp"
#include "ecompass/fusion/rotation.hpp"
#include "fusion_synthetic.hpp"
#include "process.hpp"

using namespace ecompass::fusion;
using namespace ecompass::fusion::test;
using ecompass::test::ChildProcess;

namespace {

struct Result {
  int status = -1;
  std::string output;
};

class FuseCli : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = ecompass::test::make_temp_dir("fusion_cli"); }
  std::string path(const std::string& name) const { return dir_ + "/" + name; }

  // Static attitude at 100 Hz; hard_iron is added to the magnetometer.
  std::string write_input(
      const std::string& name, int rows, bool gyro,
      const Eigen::Vector3d& hard_iron = Eigen::Vector3d::Zero(),
      const std::function<void(std::ostringstream&, int, double)>& row_hook = {}) {
    const Eigen::Quaterniond q =
        quaternion_from_euler(5 * kDegToRad, -10 * kDegToRad, 75 * kDegToRad);
    const Eigen::Vector3d f = accel_at(q), m = mag_at(q) + hard_iron;
    std::ostringstream s;
    s << "t_s,acc_x,acc_y,acc_z,mag_x,mag_y,mag_z" << (gyro ? ",gyr_x,gyr_y,gyr_z" : "") << "\n";
    for (int i = 0; i < rows; ++i) {
      const double t = 0.01 * i;
      if (row_hook) {
        row_hook(s, i, t);
        continue;
      }
      s << t << "," << f.x() << "," << f.y() << "," << f.z() << "," << m.x() << "," << m.y() << ","
        << m.z();
      if (gyro) s << ",0,0,0";
      s << "\n";
    }
    std::ofstream(path(name)) << s.str();
    return path(name);
  }

  Result fuse(std::vector<std::string> args) {
    std::vector<std::string> argv = {ecompass::test::bin("ecompass"), "fuse"};
    argv.insert(argv.end(), args.begin(), args.end());
    ChildProcess child(argv, path("log.txt"));
    Result r;
    const auto status = child.wait_for(std::chrono::seconds(60));
    r.status = status.value_or(-1);
    r.output = child.output();
    return r;
  }

  ecompass::cli::CsvTable read_output(const std::string& name) {
    auto read = ecompass::cli::read_csv(path(name));
    if (!read) throw std::runtime_error(read.error());
    return *read;
  }

  std::string dir_;
};

const std::vector<std::string> kHeader = {
    "t_s", "heading_deg", "pitch_deg", "roll_deg",          "qw",
    "qx",  "qy",          "qz",        "heading_sigma_deg", "flags"};

}  // namespace

TEST_F(FuseCli, OneRowPerInputRowAndEkfByDefaultWithGyro) {
  const std::string in = write_input("gyro.csv", 400, true);
  const Result r = fuse({"--input", in, "--output", path("out.csv")});
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("filter ekf"), std::string::npos) << r.output;
  const auto t = read_output("out.csv");
  EXPECT_EQ(t.header, kHeader);
  ASSERT_EQ(t.rows(), 400u);
  for (std::size_t i = 0; i < t.rows(); ++i) {
    EXPECT_NEAR(t.column("t_s")[i], 0.01 * static_cast<double>(i), 1e-9);
    const auto flags = static_cast<std::uint32_t>(t.column("flags")[i]);
    EXPECT_EQ(flags & kFlagNoGyro, 0u);
    EXPECT_TRUE(std::isfinite(t.column("qw")[i])) << i;  // from the first sample on
  }
  EXPECT_NEAR(t.column("heading_deg").back(), 75.0, 0.5);
  EXPECT_NEAR(t.column("pitch_deg").back(), -10.0, 0.5);
  EXPECT_NEAR(t.column("roll_deg").back(), 5.0, 0.5);
  EXPECT_GT(t.column("heading_sigma_deg").back(), 0.0);
}

TEST_F(FuseCli, ParamChangesTheFilter) {
  // --param reaches the estimator: a 10x smaller magnetometer noise density gives a smaller
  // heading sigma than the default on the same input.
  const std::string in = write_input("gyro.csv", 400, true);
  ASSERT_EQ(fuse({"--input", in, "--output", path("a.csv")}).status, 0);
  const Result r =
      fuse({"--input", in, "--output", path("b.csv"), "--param", "mag_heading_noise_density=0.02"});
  ASSERT_EQ(r.status, 0) << r.output;
  const auto a = read_output("a.csv"), b = read_output("b.csv");
  ASSERT_EQ(a.rows(), b.rows());
  EXPECT_LT(b.column("heading_sigma_deg").back(), 0.8 * a.column("heading_sigma_deg").back());
}

// `fuse --list-params` (needs no --input) lists every parameter; each default lies in its
// range, so that all of them the EKF reads, given at their defaults, are accepted and change
// nothing.
TEST_F(FuseCli, EveryParamIsListedWithADefaultInsideItsRange) {
  const Result list = fuse({"--list-params"});
  ASSERT_EQ(list.status, 0) << list.output;
  std::istringstream lines(list.output);
  std::string line;
  std::getline(lines, line);
  EXPECT_EQ(line.rfind("NAME", 0), 0u) << line;
  const std::string in = write_input("gyro.csv", 200, true);
  std::vector<std::string> args = {"--input", in, "--output", path("all.csv")};
  int n = 0;
  while (std::getline(lines, line)) {
    std::istringstream row(line);
    std::string name, filters, range;
    double value = NAN;
    row >> name >> value >> filters >> std::ws;
    std::getline(row, range);
    ASSERT_TRUE(std::isfinite(value)) << line;
    ASSERT_GE(range.size(), 5u) << line;
    const double lo = std::stod(range.substr(1));
    const std::string hi_text = range.substr(range.find(", ") + 2);
    const double hi =
        hi_text.rfind("inf", 0) == 0 ? std::numeric_limits<double>::infinity() : std::stod(hi_text);
    EXPECT_TRUE(range.front() == '(' ? value > lo : value >= lo) << line;
    EXPECT_LE(value, hi) << line;
    ++n;
    if (("," + filters + ",").find(",ekf,") == std::string::npos) continue;
    std::ostringstream assignment;
    assignment << name << "=" << std::setprecision(17) << value;
    args.insert(args.end(), {"--param", assignment.str()});
  }
  EXPECT_EQ(n, 37);
  EXPECT_EQ(args.size(), 4u + 2u * 34u);  // the KF's own 3 are not the EKF's
  ASSERT_EQ(fuse({"--input", in, "--output", path("defaults.csv")}).status, 0);
  const Result all = fuse(args);
  ASSERT_EQ(all.status, 0) << all.output;
  std::ifstream a(path("all.csv")), d(path("defaults.csv"));
  std::stringstream at, dt;
  at << a.rdbuf();
  dt << d.rdbuf();
  EXPECT_EQ(at.str(), dt.str());
}

// A parameter of another filter would change nothing: refused, naming the filter that reads it.
TEST_F(FuseCli, AParamTheFilterDoesNotReadIsRefused) {
  const std::string in = write_input("gyro.csv", 100, true);
  Result r =
      fuse({"--input", in, "--output", path("a.csv"), "--param", "kf_heading_noise_density=1"});
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("'kf_heading_noise_density' is read by the kf filter only, not by ekf"),
            std::string::npos)
      << r.output;
  r = fuse({"--input", in, "--output", path("b.csv"), "--filter", "kf", "--param",
            "mag_gate_base_deg=3"});
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("read by the ekf,ukf filter only, not by kf"), std::string::npos)
      << r.output;
  r = fuse({"--input", in, "--output", path("c.csv"), "--filter", "kf", "--param",
            "kf_heading_noise_density=1"});
  EXPECT_EQ(r.status, 0) << r.output;
}

TEST_F(FuseCli, KfWithoutGyroColumnsAndUkfOnRequest) {
  const std::string in = write_input("nogyro.csv", 300, false);
  Result r = fuse({"--input", in, "--output", path("out.csv")});
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("filter kf"), std::string::npos) << r.output;
  auto t = read_output("out.csv");
  ASSERT_EQ(t.rows(), 300u);
  EXPECT_NE(static_cast<std::uint32_t>(t.column("flags").back()) & kFlagNoGyro, 0u);
  EXPECT_NEAR(t.column("heading_deg").back(), 75.0, 1.0);

  const std::string in_gyro = write_input("gyro.csv", 300, true);
  r = fuse({"--input", in_gyro, "--output", path("out_ukf.csv"), "--filter", "ukf"});
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("filter ukf"), std::string::npos);
  EXPECT_EQ(read_output("out_ukf.csv").rows(), 300u);
}

TEST_F(FuseCli, SmoothIsAnOptInForTheKfOnly) {
  // A slow level turn without gyroscope: --smooth keeps the format (one row per input row, the
  // same columns, times), is valid from the first row, and the smoothed start is settled.
  const std::string in = write_input(
      "turn.csv", 400, false, Eigen::Vector3d::Zero(), [&](std::ostringstream& s, int, double t) {
        const Eigen::Quaterniond q = quaternion_from_euler(0, 0, (350.0 + 20.0 * t) * kDegToRad);
        const Eigen::Vector3d f = accel_at(q), m = mag_at(q);
        s << t << "," << f.x() << "," << f.y() << "," << f.z() << "," << m.x() << "," << m.y()
          << "," << m.z() << "\n";
      });
  Result r = fuse({"--input", in, "--output", path("causal.csv")});
  ASSERT_EQ(r.status, 0) << r.output;
  r = fuse({"--input", in, "--output", path("smooth.csv"), "--smooth"});
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("smoothed"), std::string::npos) << r.output;
  const auto causal = read_output("causal.csv"), smooth = read_output("smooth.csv");
  EXPECT_EQ(smooth.header, kHeader);
  ASSERT_EQ(smooth.rows(), 400u);
  for (std::size_t i = 0; i < smooth.rows(); ++i) {
    EXPECT_DOUBLE_EQ(smooth.column("t_s")[i], causal.column("t_s")[i]);
    const double truth = 350.0 + 20.0 * 0.01 * static_cast<double>(i);
    EXPECT_LT(std::abs(heading_diff_deg(smooth.column("heading_deg")[i], truth)), 2.0) << i;
  }
  // The causal filter is settling at the start, the smoothed output is not.
  EXPECT_NE(static_cast<std::uint32_t>(causal.column("flags")[0]) & kFlagInitializing, 0u);
  EXPECT_LT(smooth.column("heading_sigma_deg")[0], causal.column("heading_sigma_deg")[0]);
  // The last row has no later samples: smoothing leaves it as it was.
  EXPECT_DOUBLE_EQ(smooth.column("heading_deg").back(), causal.column("heading_deg").back());

  // The quaternion filters have no smoother: a usage error naming why and what to use.
  const std::string in_gyro = write_input("gyro.csv", 100, true);
  for (const char* filter : {"", "ekf", "ukf"}) {
    std::vector<std::string> args = {"--input", in_gyro, "--output", path("bad.csv"), "--smooth"};
    if (*filter != '\0') args.insert(args.end(), {"--filter", filter});
    r = fuse(args);
    EXPECT_EQ(r.status, 2) << filter;
    EXPECT_NE(r.output.find("--smooth works with --filter kf only"), std::string::npos) << r.output;
  }
}

TEST_F(FuseCli, NanSamplesMidStreamArePredictedOverAndFlagged) {
  const Eigen::Quaterniond q =
      quaternion_from_euler(5 * kDegToRad, -10 * kDegToRad, 75 * kDegToRad);
  const Eigen::Vector3d f = accel_at(q), m = mag_at(q);
  const std::string in = write_input(
      "nan.csv", 300, true, Eigen::Vector3d::Zero(), [&](std::ostringstream& s, int i, double t) {
        s << t << ",";
        if (i == 150)
          s << "nan,,nan,";
        else
          s << f.x() << "," << f.y() << "," << f.z() << ",";
        s << m.x() << "," << m.y() << "," << (i == 151 ? "NaN" : std::to_string(m.z()))
          << ",0,0,0\n";
      });
  const Result r = fuse({"--input", in, "--output", path("out.csv")});
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("NaN"), std::string::npos) << r.output;  // warned, not fatal
  const auto t = read_output("out.csv");
  ASSERT_EQ(t.rows(), 300u);
  EXPECT_NE(static_cast<std::uint32_t>(t.column("flags")[150]) & kFlagSampleSkipped, 0u);
  EXPECT_NE(static_cast<std::uint32_t>(t.column("flags")[151]) & kFlagSampleSkipped, 0u);
  EXPECT_EQ(static_cast<std::uint32_t>(t.column("flags")[160]) & kFlagSampleSkipped, 0u);
  EXPECT_EQ(static_cast<std::uint32_t>(t.column("flags")[149]) & kFlagSampleSkipped, 0u);
  EXPECT_TRUE(std::isfinite(t.column("heading_deg")[150]));
  EXPECT_NEAR(t.column("heading_deg")[151], 75.0, 1.0);
}

TEST_F(FuseCli, DeclinationCalibrationAndPlot) {
  const Eigen::Vector3d hard_iron(12.0, -7.0, 4.0);
  const std::string in = write_input("raw.csv", 300, true, hard_iron);
  const std::string calib = path("calib.json");
  std::ofstream(calib) << R"({"hard_iron_uT": [12.0, -7.0, 4.0],
    "soft_iron": [[1,0,0],[0,1,0],[0,0,1]], "field_uT": 50.0, "dip_deg": 60.0})";
  const Result r = fuse({"--input", in, "--output", path("out.csv"), "--calibration", calib,
                         "--declination-deg", "10", "--plot", path("plot.svg")});
  ASSERT_EQ(r.status, 0) << r.output;
  const auto t = read_output("out.csv");
  EXPECT_NEAR(t.column("heading_deg").back(), 85.0, 0.5);  // true = magnetic 75 + 10
  EXPECT_EQ(static_cast<std::uint32_t>(t.column("flags").back()) & kFlagTrueHeadingInvalid, 0u);
  const auto text = ecompass::cli::read_file(path("plot.svg"));
  ASSERT_TRUE(text) << text.error();
  EXPECT_NE(text->find("<svg"), std::string::npos);
  EXPECT_NE(text->find("heading"), std::string::npos);

  // Without the calibration the hard iron pulls the heading away.
  const Result raw = fuse({"--input", in, "--output", path("raw_out.csv")});
  ASSERT_EQ(raw.status, 0);
  EXPECT_GT(
      std::abs(heading_diff_deg(read_output("raw_out.csv").column("heading_deg").back(), 75.0)),
      3.0);
}

// A calibration rated poor, or one that does not fit the recording (a hard iron 300 uT off), was
// used without a word: only the per-row flags showed it.
TEST_F(FuseCli, APoorOrMisfittingCalibrationIsSaid) {
  const std::string in = write_input("raw.csv", 300, true, Eigen::Vector3d(12.0, -7.0, 4.0));
  std::ofstream(path("poor.json")) << R"({"hard_iron_uT": [12.0, -7.0, 4.0],
    "soft_iron": [[1,0,0],[0,1,0],[0,0,1]], "field_uT": 50.0, "dip_deg": 60.0,
    "quality": "poor", "fit_error_pct": 6.5, "coverage_pct": 20, "hint": "turn it upside down"})";
  const Result poor =
      fuse({"--input", in, "--output", path("p.csv"), "--calibration", path("poor.json")});
  ASSERT_EQ(poor.status, 0) << poor.output;
  EXPECT_NE(poor.output.find("is rated poor (fit error 6.5 %"), std::string::npos) << poor.output;
  EXPECT_NE(poor.output.find("turn it upside down"), std::string::npos) << poor.output;
  EXPECT_EQ(poor.output.find("MAG_DISTURBED"), std::string::npos) << poor.output;
  std::ofstream(path("off.json")) << R"({"hard_iron_uT": [312.0, -7.0, 4.0],
    "soft_iron": [[1,0,0],[0,1,0],[0,0,1]], "field_uT": 50.0, "dip_deg": 60.0})";
  const Result off =
      fuse({"--input", in, "--output", path("o.csv"), "--calibration", path("off.json")});
  ASSERT_EQ(off.status, 0) << off.output;
  EXPECT_NE(off.output.find("MAG_DISTURBED on "), std::string::npos) << off.output;
  EXPECT_NE(off.output.find("the field is mostly not the expected one"), std::string::npos)
      << off.output;
}

TEST_F(FuseCli, BadInputIsAClearError) {
  // status 1: the input is at fault; 2: an option's value (README: a usage error).
  auto expect_error = [&](const std::string& csv, const std::string& needle,
                          std::vector<std::string> extra = {}, int status = 1) {
    std::ofstream(path("bad.csv")) << csv;
    std::vector<std::string> args = {"--input", path("bad.csv"), "--output", path("bad_out.csv")};
    args.insert(args.end(), extra.begin(), extra.end());
    const Result r = fuse(args);
    EXPECT_EQ(r.status, status) << csv;
    EXPECT_NE(r.output.find(needle), std::string::npos)
        << "wanted '" << needle << "' in: " << r.output;
  };
  const std::string header = "t_s,acc_x,acc_y,acc_z,mag_x,mag_y,mag_z\n";
  const std::string row = ",0,0,-9.8,20,0,40\n";
  expect_error("t_s,acc_x,acc_y,acc_z,mag_x,mag_y\n0,0,0,-9.8,20,0\n", "mag_z");
  expect_error(header + "0" + row + "0.02" + row + "0.01" + row, "not increasing");
  expect_error(header + "0" + row + "0.01" + row + "0.02" + row + "0.03" + row + "5" + row, "gap");
  // t_s in milliseconds: rows 10 "s" apart, which no filter can bridge (headings 100 deg off).
  expect_error(header + "0" + row + "10" + row + "20" + row + "30" + row,
               "the median interval between rows is 10 s, longer than the 0.5 s");
  expect_error(header + "0" + row + "nan" + row, "t_s");
  expect_error(header + "0" + row + "0.01" + row, "gyr", {"--filter", "ekf"}, 2);
  expect_error(header + "0" + row + "0.01" + row, "kf, ekf or ukf", {"--filter", "madgwick"}, 2);
  expect_error(header + "0,nan,nan,nan,20,0,40\n0.01,nan,nan,nan,20,0,40\n", "acc_x");
  expect_error("t_s,acc_x,acc_y,acc_z,mag_x,mag_y,mag_z,gyr_x\n0,0,0,-9.8,20,0,40,0\n", "gyr_y");
  // --param: an unknown name is refused naming the known ones; a value must be a number.
  expect_error(header + "0" + row + "0.01" + row, "accel_lowpass_tau_s", {"--param", "no_such=1"},
               2);
  expect_error(header + "0" + row + "0.01" + row, "NAME=NUMBER",
               {"--param", "accel_lowpass_tau_s=fast"}, 2);
  expect_error(header + "0" + row + "0.01" + row, "'mag_alignment_noise_density' must be > 0",
               {"--param", "mag_alignment_noise_density=-0.1"}, 2);
  // Zero noise made the KF confident and wrong (109 deg off, sigma 0.6 deg); a sigma floor of
  // 1e300 deg wrote inf as the sigma. 0 stays allowed where it means off.
  expect_error(header + "0" + row + "0.01" + row,
               "'kf_angular_acceleration_noise_density' must be > 0, not 0",
               {"--filter", "kf", "--param", "kf_angular_acceleration_noise_density=0"}, 2);
  expect_error(header + "0" + row + "0.01" + row,
               "'heading_sigma_floor_deg' must be >= 0 and <= 180, not 1e+300",
               {"--param", "heading_sigma_floor_deg=1e300"}, 2);
  expect_error(header + "0" + row + "0.01" + row, "'accel_lowpass_tau_s' must be > 0",
               {"--param", "accel_lowpass_tau_s=0"}, 2);
  // A name given twice was the last one's, without a word.
  expect_error(header + "0" + row + "0.01" + row, "--param: accel_lowpass_tau_s is given twice",
               {"--param", "accel_lowpass_tau_s=1", "--param", "accel_lowpass_tau_s=2"}, 2);
  // Decimal only: std::stod would read 0x10 as 16.
  expect_error(header + "0" + row + "0.01" + row, "NAME=NUMBER",
               {"--param", "accel_lowpass_tau_s=0x10"}, 2);
  std::ofstream(path("ok.csv")) << header << "0" << row << "0.01" << row;
  const Result r = fuse({"--input", path("ok.csv"), "--output", path("o.csv"), "--calibration",
                         path("missing.json")});
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.output.find("missing.json"), std::string::npos) << r.output;
}
