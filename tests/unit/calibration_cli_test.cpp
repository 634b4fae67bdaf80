// `ecompass calibrate` run as a child process on small CSV files.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>

#include "atomic_file.hpp"
#include "calibration_sim.hpp"
#include "ecompass/calibration/calibration_json.hpp"

using namespace ecompass::calibration;
using namespace ecompass::calibration::testing;

namespace {

namespace fs = std::filesystem;

struct RunResult {
  int exit_code = -1;
  std::string output;  // stdout + stderr
};

// Runs a shell command line, stdout and stderr together.
RunResult run_command(const std::string& cmd) {
  RunResult r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  char buf[4096];
  while (fgets(buf, sizeof buf, p)) r.output += buf;
  const int status = pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

RunResult run_ecompass(const std::string& args) {
  return run_command(std::string(ECOMPASS_BIN_DIR) + "/ecompass " + args + " 2>&1");
}

RunResult run_cli(const std::string& args) {
  return run_ecompass("calibrate " + args);
}

class CalibrateCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("ecompass_calib_cli_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    if (!fs::exists(std::string(ECOMPASS_BIN_DIR) + "/ecompass"))
      GTEST_SKIP() << "ecompass binary not built";
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  std::string write_csv(const std::string& name, const SimCase& c, bool accel = true) {
    const SimData d = simulate(c);
    std::ofstream out(path(name));
    out << "t_s,mag_x,mag_y,mag_z" << (accel ? ",acc_x,acc_y,acc_z" : "") << ",other\n";
    for (std::size_t i = 0; i < d.mag.size(); ++i) {
      out << i * 0.01 << "," << d.mag[i].x() << "," << d.mag[i].y() << "," << d.mag[i].z();
      if (accel) out << "," << d.accel[i].x() << "," << d.accel[i].y() << "," << d.accel[i].z();
      out << ",7\n";
    }
    return path(name);
  }
  fs::path dir_;
};

}  // namespace

TEST_F(CalibrateCli, GoodFitWritesJsonAndPlot) {
  SimCase c = random_case(2, Coverage::kSphere);
  c.samples = 600;
  const std::string in = write_csv("good.csv", c);
  const RunResult r =
      run_cli("--input " + in + " --output " + path("cal.json") + " --plot " + path("cal.svg"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  auto cal = ecompass::calibration::load_calibration_json(path("cal.json"));
  ASSERT_TRUE(cal.has_value()) << cal.error();
  EXPECT_EQ(cal->quality, "good");
  EXPECT_EQ(cal->model, "full");
  EXPECT_EQ(cal->samples, 600u);
  EXPECT_LT((cal->hard_iron_uT - c.hard_iron_uT).norm() / c.field_uT, 0.015);
  EXPECT_NEAR(cal->dip_deg, c.dip_deg, 1.0);
  EXPECT_TRUE(std::isfinite(cal->heading_uncertainty_deg));
  MagCalibration mc;
  mc.hard_iron_uT = cal->hard_iron_uT;
  mc.soft_iron = cal->soft_iron;
  EXPECT_LE(heading_rms_error_deg(mc, c), 0.3);
  const auto text = ecompass::cli::read_file(path("cal.svg"));
  ASSERT_TRUE(text) << text.error();
  EXPECT_NE(text->find("<svg"), std::string::npos);
  EXPECT_NE(text->find("calibrated"), std::string::npos);
}

TEST_F(CalibrateCli, PoorFitExits3AndStillWritesJson) {
  SimCase c = random_case(3, Coverage::kTilt30);
  c.samples = 200;
  c.mag_noise_uT = 0.6;
  const std::string in = write_csv("poor.csv", c);
  const RunResult r =
      run_cli("--input " + in + " --output " + path("poor.json") + " --uncertainty-limit-deg 0.05");
  ASSERT_EQ(r.exit_code, 3) << r.output;
  auto cal = ecompass::calibration::load_calibration_json(path("poor.json"));
  ASSERT_TRUE(cal.has_value()) << cal.error();
  EXPECT_EQ(cal->quality, "poor");
  EXPECT_FALSE(cal->hint.empty());
}

TEST_F(CalibrateCli, BadCellReportsItsLine) {
  {
    std::ofstream out(path("bad.csv"));
    out << "mag_x,mag_y,mag_z\n1,2,3\n4,5,6\n7,abc,9\n";
  }
  const RunResult r = run_cli("--input " + path("bad.csv") + " --output " + path("x.json"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find(":4"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(path("x.json")));
}

// 1e400 and 1e-400 are numbers no double holds: said so, not called "not a number".
TEST_F(CalibrateCli, ACellBeyondADoublesRangeIsNamedSo) {
  for (const char* cell : {"1e400", "-1e400", "1e-400"}) {
    {
      std::ofstream out(path("big.csv"));
      out << "mag_x,mag_y,mag_z\n1,2,3\n4," << cell << ",6\n";
    }
    const RunResult r = run_cli("--input " + path("big.csv") + " --output " + path("x.json"));
    EXPECT_EQ(r.exit_code, 1) << cell;
    EXPECT_NE(r.output.find(":3: column 'mag_y': beyond the range of a double"), std::string::npos)
        << r.output;
  }
}

TEST_F(CalibrateCli, NanCellReportsItsLine) {
  {
    std::ofstream out(path("nan.csv"));
    out << "mag_x,mag_y,mag_z\n1,2,3\n4,5,6\n7,8,9\n10,,12\n";
  }
  const RunResult r = run_cli("--input " + path("nan.csv") + " --output " + path("x.json"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find(":5"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("mag_y"), std::string::npos) << r.output;
}

TEST_F(CalibrateCli, MissingColumnIsNamed) {
  {
    std::ofstream out(path("cols.csv"));
    out << "mag_x,mag_y\n1,2\n";
  }
  const RunResult r = run_cli("--input " + path("cols.csv") + " --output " + path("x.json"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("mag_z"), std::string::npos) << r.output;
}

TEST_F(CalibrateCli, MissingFileAndTooFewSamplesFail) {
  RunResult r = run_cli("--input " + path("nope.csv") + " --output " + path("x.json"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("nope.csv"), std::string::npos) << r.output;
  SimCase c;
  c.samples = 8;
  r = run_cli("--input " + write_csv("few.csv", c) + " --output " + path("x.json"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("too few samples"), std::string::npos) << r.output;
  // One line only.
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
}

TEST_F(CalibrateCli, BadModelIsAnError) {
  SimCase c;
  c.samples = 100;
  const RunResult r = run_cli("--input " + write_csv("m.csv", c) + " --output " + path("x.json") +
                              " --model cubic");
  EXPECT_NE(r.exit_code, 0);
}

namespace {

// A calibration file with one key's JSON text replaced.
std::string calibration_text(const std::string& soft_iron = "[[1,0,0],[0,1,0],[0,0,1]]",
                             const std::string& field = "50") {
  return "{\"hard_iron_uT\": [1, 2, 3], \"soft_iron\": " + soft_iron + ", \"field_uT\": " + field +
         "}";
}

std::string parse_error(const std::string& text) {
  const auto parsed = ecompass::calibration::parse_calibration_json(text);
  EXPECT_FALSE(parsed.has_value()) << text;
  return parsed.error();
}

}  // namespace

TEST(CalibrationJson, ImplausibleCalibrationsAreRefusedNamingTheKey) {
  const auto good = ecompass::calibration::parse_calibration_json(calibration_text());
  ASSERT_TRUE(good.has_value()) << good.error();
  EXPECT_NE(parse_error(calibration_text("[[-1,0,0],[0,-1,0],[0,0,-1]]")).find("determinant -1"),
            std::string::npos);
  EXPECT_NE(parse_error(calibration_text("[[1,0,0],[0,1,0],[0,0,-1]]")).find("reflection"),
            std::string::npos);
  EXPECT_NE(parse_error(calibration_text("[[1,0.2,0],[0,1,0],[0,0,1]]")).find("not symmetric"),
            std::string::npos);
  EXPECT_NE(parse_error(calibration_text("[[1e308,0,0],[0,1,0],[0,0,1]]")).find("soft_iron"),
            std::string::npos);
  EXPECT_NE(parse_error(calibration_text("[[1,0,0],[0,1,0],[0,0,1]]", "0")).find("field_uT"),
            std::string::npos);
  EXPECT_NE(parse_error(calibration_text("[[1,0,0],[0,1,0],[0,0,1]]", "1e200")).find("field_uT"),
            std::string::npos);
  EXPECT_NE(parse_error(calibration_text("[[1,0,0],[0,1,0],[0,0,1]]", "1e999")).find("overflow"),
            std::string::npos);
  // A number of 3000 digits: named, not quoted whole.
  const std::string huge =
      parse_error(calibration_text("[[1,0,0],[0,1,0],[0,0,1]]", "1e" + std::string(3000, '9')));
  EXPECT_NE(huge.find("overflow"), std::string::npos) << huge;
  EXPECT_LT(huge.size(), 400u) << huge;
  EXPECT_NE(parse_error(calibration_text("[[1,0,0],[0,1,0],[0,0,1]]", "-50")).find("field_uT"),
            std::string::npos);
}

TEST(CalibrationJson, SyntaxErrorNamesLineAndColumn) {
  const std::string error =
      parse_error("{\n  \"hard_iron_uT\": [1, 2, 3],\n  \"soft_iron\": [[1,0,0] [0,1,0]]\n}");
  EXPECT_NE(error.find("not valid JSON"), std::string::npos) << error;
  EXPECT_NE(error.find("line 3, column"), std::string::npos) << error;
  EXPECT_NE(parse_error(std::string(100000, '[')).find("nested"), std::string::npos);
}

TEST(CalibrationJson, AKeyGivenTwiceIsRefusedNamingIt) {
  // nlohmann::json keeps the last of two equal keys: the first value would be ignored unseen.
  const std::string identity = "[[1,0,0],[0,1,0],[0,0,1]]";
  const std::string error = parse_error(calibration_text(identity, "50, \"field_uT\": 45"));
  EXPECT_NE(error.find("key \"field_uT\" given twice"), std::string::npos) << error;
  // The same name in two different objects is not a duplicate (here refused for its type).
  const std::string nested =
      parse_error(calibration_text(identity, "50, \"quality\": {\"field_uT\": 1}"));
  EXPECT_EQ(nested.find("given twice"), std::string::npos) << nested;
  EXPECT_NE(nested.find("quality"), std::string::npos) << nested;
}

TEST(CalibrationJson, AnUnknownKeyIsRefusedNamingIt) {
  const std::string error =
      parse_error(calibration_text("[[1,0,0],[0,1,0],[0,0,1]]", "50, \"dip\": 60"));
  EXPECT_NE(error.find("unknown key 'dip'"), std::string::npos) << error;
  EXPECT_NE(error.find("dip_deg"), std::string::npos) << error;
}

TEST_F(CalibrateCli, FuseRefusesAReflectedSoftIron) {
  SimCase c;
  c.samples = 200;
  const std::string csv = write_csv("fuse_in.csv", c);
  { std::ofstream(path("mirror.json")) << calibration_text("[[1,0,0],[0,-1,0],[0,0,1]]"); }
  const RunResult r = run_ecompass("fuse --input " + csv + " --calibration " + path("mirror.json") +
                                   " --output " + path("heading.csv"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("mirror.json"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("reflection"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(path("heading.csv")));
}

TEST_F(CalibrateCli, CalibratorRefusesAReflectedSoftIron) {
  // Run without any network (unshare -n): had the file been accepted, the component would have
  // started DDS, which must not reach this machine's network.
  if (std::system("unshare -n true 2>/dev/null") != 0)
    GTEST_SKIP() << "unshare -n (a private network namespace) not permitted";
  { std::ofstream(path("mirror.json")) << calibration_text("[[-1,0,0],[0,-1,0],[0,0,-1]]"); }
  const RunResult r = run_command("unshare -n " + std::string(ECOMPASS_BIN_DIR) +
                                  "/ecompass calibrator --calibration " + path("mirror.json") +
                                  " --state " + path("state.json") + " --duration 2 2>&1");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("determinant -1"), std::string::npos) << r.output;
}

TEST_F(CalibrateCli, PoorVerdictJsonDescribesTheCalibrationWritten) {
  SimCase noisy = random_case(3, Coverage::kTilt30);
  noisy.samples = 200;
  noisy.mag_noise_uT = 0.6;
  SimCase soft;
  soft.distortion = random_soft_iron(*std::make_unique<std::mt19937>(3));
  const struct {
    std::string name, args;
    SimCase c;
    bool accel;
  } cases[] = {{"band", "", noisy, true}, {"sphere", " --model sphere", soft, true}};
  for (const auto& k : cases) {
    const std::string in = write_csv(k.name + ".csv", k.c, k.accel);
    const RunResult r = run_cli("--input " + in + " --output " + path(k.name + ".json") + k.args);
    ASSERT_EQ(r.exit_code, 3) << k.name << ": " << r.output;
    const auto cal = ecompass::calibration::load_calibration_json(path(k.name + ".json"));
    ASSERT_TRUE(cal.has_value()) << cal.error();
    EXPECT_EQ(cal->quality, "poor");
    // |m_cal| of the written calibration over the same readings.
    const SimData d = simulate(k.c);
    double sum = 0.0, ss = 0.0;
    for (const auto& m : d.mag) {
      // The CSV holds the readings as printed (6 significant digits): use those.
      auto as_printed = [](double v) {
        std::ostringstream o;
        o << v;
        return std::stod(o.str());
      };
      const Eigen::Vector3d printed(as_printed(m.x()), as_printed(m.y()), as_printed(m.z()));
      const double norm = cal->apply(printed).norm();
      sum += norm;
      ss += std::pow(norm - cal->field_uT, 2);
    }
    const double n = static_cast<double>(d.mag.size());
    const double measured_pct = 100.0 * std::sqrt(ss / n) / cal->field_uT;
    EXPECT_NEAR(cal->fit_error_pct, measured_pct, 0.02 * measured_pct) << k.name;
    EXPECT_NEAR(sum / n, cal->field_uT, cal->field_uT * cal->fit_error_pct / 100.0) << k.name;
  }
}

TEST_F(CalibrateCli, LimitsOutsideWhatLoadersAcceptAreUsageErrors) {
  SimCase c;
  c.samples = 100;
  const std::string in = write_csv("lim.csv", c);
  for (const std::string bad :
       {"--uncertainty-limit-deg nan", "--uncertainty-limit-deg 0", "--max-field-uT 1e300",
        "--min-field-uT 0", "--min-field-uT 80 --max-field-uT 40"}) {
    const RunResult r = run_cli("--input " + in + " --output " + path("lim.json") + " " + bad);
    EXPECT_TRUE(r.exit_code == 1 || r.exit_code == 2)
        << bad << ": exit " << r.exit_code << ", " << r.output;
    EXPECT_NE(r.output.find(bad.substr(0, bad.find(' '))), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(path("lim.json"))) << bad;
  }
}

TEST_F(CalibrateCli, OutputsAreReplacedTogetherOrNotAtAll) {
  SimCase c = random_case(2, Coverage::kSphere);
  c.samples = 400;
  const std::string in = write_csv("both.csv", c);
  const auto before = ecompass::cli::read_file(in);
  ASSERT_TRUE(before) << before.error();
  RunResult r = run_cli("--input " + in + " --output " + in);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("same file"), std::string::npos) << r.output;
  auto after = ecompass::cli::read_file(in);
  ASSERT_TRUE(after) << after.error();
  EXPECT_EQ(*after, *before) << "the input was replaced";
  // A plot that cannot be written leaves the previous calibration in place.
  { std::ofstream(path("keep.json")) << "previous"; }
  r = run_cli("--input " + in + " --output " + path("keep.json") + " --plot " +
              path("no/such/dir/p.svg"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  after = ecompass::cli::read_file(path("keep.json"));
  ASSERT_TRUE(after) << after.error();
  EXPECT_EQ(*after, "previous");
}
