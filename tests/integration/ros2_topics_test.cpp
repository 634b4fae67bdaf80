// The ROS 2 topics (--ros2) of the real pipeline, read by an independent subscriber: a Cyclone
// DDS program (tests/interop/cyclone_ros2_sub.c) built with idlc from the ROS 2 IDL that
// idl/ros2 generates, as a ROS 2 node on rmw_cyclonedds_cpp would read them. Values, units,
// frames and stamps are checked against what the pipeline publishes on its own topics at the same
// stamps (ecompass echo). The reader's raw ROS 2 topics and `ecompass status` are read through
// the real command. Runs confined (private namespace, loopback).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "csv_rows.hpp"
#include "heading_log.hpp"
#include "process.hpp"
#include "ros_frames.hpp"

namespace {
using ecompass::test::bin;
using ecompass::test::ChildProcess;
using ecompass::test::csv_rows;
using ecompass::test::eventually;
using ecompass::test::read_text;
using ecompass::test::Row;
using namespace std::chrono_literals;

constexpr double kDeg = M_PI / 180.0;

// The lines of the Cyclone subscriber that start with `kind`, split at blanks.
std::vector<std::vector<std::string>> lines_of(const std::string& text, const std::string& kind) {
  std::vector<std::vector<std::string>> out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream words(line);
    std::vector<std::string> w;
    for (std::string s; words >> s;) w.push_back(s);
    if (!w.empty() && w[0] == kind) out.push_back(std::move(w));
  }
  return out;
}

// "SEC NANOSEC" as the echo CSV spells a stamp ("SEC.NNNNNNNNN").
std::string stamp_text(const std::string& sec, const std::string& nanosec) {
  std::string ns = nanosec;
  ns.insert(0, 9 - ns.size(), '0');
  return sec + "." + ns;
}

std::map<std::string, Row> by_stamp(const std::vector<Row>& rows) {
  std::map<std::string, Row> m;
  for (const auto& r : rows) m[r.at("stamp_s")] = r;
  return m;
}

// Equal as far as our CSV's 6 significant digits ("{:.6g}") tell.
bool near6(double got, double csv_value) {
  return std::abs(got - csv_value) <= 1e-5 * std::max(std::abs(csv_value), 1e-12);
}
// A variance in rad^2 against a sigma in degrees from our CSV (6 decimals).
bool near_variance(double variance, double sigma_deg) {
  const double want = std::pow(sigma_deg * kDeg, 2);
  return std::abs(variance - want) <= 2e-4 * want + 1e-12;
}

double num(const std::string& s) {
  return std::stod(s);
}
double num(const Row& r, const std::string& column) {
  return std::stod(r.at(column));
}

class Ros2Topics : public ecompass::test::ProcessTest {
 protected:
  int run(const std::vector<std::string>& argv, const std::string& log) {
    ChildProcess p(argv, path(log));
    return p.wait_for(120s).value_or(-1);
  }
};

TEST_F(Ros2Topics, CycloneReadsImuMagAndHeadingOfThePipeline) {
  if (!std::ifstream(bin("cyclone_ros2_sub")))
    GTEST_SKIP()
        << "cyclone_ros2_sub not built (Cyclone DDS missing: apt-get install cyclonedds-dev)";
  // A calibration made offline from the same log, so calibrated samples flow from the start.
  ASSERT_EQ(run(cmd({"sim", "--scenario", "tumble", "--duration", "60", "--seed", "5", "--output",
                     path("a.log")}),
                "sim.txt"),
            0)
      << read_text(path("sim.txt"));
  ASSERT_EQ(run(cmd({"decode", "--input", path("a.log"), "--output", path("in.csv")}), "dec.txt"),
            0);
  ASSERT_EQ(
      run(cmd({"calibrate", "--input", path("in.csv"), "--output", path("cal.json")}), "cal.txt"),
      0)
      << read_text(path("cal.txt"));
  // The fusion's ROS 2 output through the real --config path; the reader's by the flag.
  std::ofstream(path("fusion.yaml")) << "ros2: true\nframe-id: test_imu\nfilter: ekf\n"
                                        "align-window: 10\nstale-after: 10\n";

  auto echo = [&](const std::string& topic, const std::string& log) {
    return std::make_unique<ChildProcess>(cmd({"echo", topic, "--csv", "--duration", "100"}),
                                          path(log));
  };
  auto heading = echo("ecompass/heading", "heading.txt");
  auto calibrated = echo("ecompass/calibrated/mag", "calibrated.txt");
  auto accel = echo("ecompass/raw/accel", "accel.txt");
  auto gyro = echo("ecompass/raw/gyro", "gyro.txt");
  auto raw_mag = echo("ecompass/raw/mag", "raw_mag.txt");
  auto imu_raw = echo("rt/ecompass/imu_raw", "imu_raw.txt");
  auto mag_raw = echo("/ecompass/mag_raw", "mag_raw.txt");  // the ROS 2 spelling of the name
  // Cyclone prints 50 of each ROS 2 topic after its first 1000 (5 s of the 30 s replay): the
  // reader starts once any subscriber matched (the fusion's), so on a loaded host the echoes
  // compared against can miss the first samples (CI runs: 22, and more than 50).
  ChildProcess cyclone({bin("cyclone_ros2_sub"), "rt/ecompass", "50", "150", "1000"},
                       path("cyc.txt"));
  ChildProcess calibrator(
      cmd({"calibrator", "--calibration", path("cal.json"), "--state", path("st.json")}),
      path("calibrator.txt"));
  ChildProcess fusion(cmd({"fusion", "--config", path("fusion.yaml")}), path("fusion.txt"));
  ASSERT_TRUE(
      eventually([&] { return fusion.output().find("calibration #") != std::string::npos; }, 60s))
      << fusion.output();
  ChildProcess reader(
      cmd({"reader", "--candump", path("a.log"), "--pace", "--speed", "2", "--ros2"}),
      path("reader.txt"));
  // While the log plays (30 s): status lists the ROS 2 topics beside the components.
  ChildProcess status(cmd({"status", "--wait", "6"}), path("status.txt"));
  ASSERT_EQ(cyclone.wait_for(150s).value_or(-1), 0) << cyclone.output() << "\n--- fusion:\n"
                                                    << fusion.output();
  ASSERT_EQ(status.wait_for(60s).value_or(-1), 0) << status.output();
  ASSERT_EQ(reader.wait_for(150s).value_or(-1), 0) << reader.output();
  std::this_thread::sleep_for(2s);  // the last samples on their way to the echoes
  for (auto* p : {heading.get(), calibrated.get(), accel.get(), gyro.get(), raw_mag.get(),
                  imu_raw.get(), mag_raw.get()})
    p->stop();
  fusion.stop();

  const auto native_heading = by_stamp(csv_rows(heading->output(), "sensor_id"));
  const auto native_mag = by_stamp(csv_rows(calibrated->output(), "sensor_id"));
  const auto native_accel = by_stamp(csv_rows(accel->output(), "sensor_id"));
  const auto native_gyro = csv_rows(gyro->output(), "sensor_id");
  ASSERT_GT(native_heading.size(), 100u) << heading->output();

  // Imu: frame, unit quaternion equal to ours turned into ENU/FLU, covariance from our sigmas,
  // rates and specific force of our samples in FLU, stamped like the heading it came with.
  const auto imus = lines_of(cyclone.output(), "imu");
  ASSERT_EQ(imus.size(), 50u);
  double first_gyro_s = std::numeric_limits<double>::infinity();
  for (const auto& g : native_gyro) first_gyro_s = std::min(first_gyro_s, num(g, "stamp_s"));
  int compared = 0, gyro_checked = 0;
  for (const auto& w : imus) {
    ASSERT_EQ(w.size(), 19u);
    EXPECT_EQ(w[3], "test_imu");
    const Eigen::Quaterniond q(num(w[7]), num(w[4]), num(w[5]), num(w[6]));
    EXPECT_NEAR(q.norm(), 1.0, 1e-9);
    const auto it = native_heading.find(stamp_text(w[1], w[2]));
    if (it == native_heading.end()) continue;
    const Row& h = it->second;
    ++compared;
    const Eigen::Quaterniond ours(num(h, "qw"), num(h, "qx"), num(h, "qy"), num(h, "qz"));
    const Eigen::Quaterniond want = ecompass::ros2::enu_flu_from_ned_frd(ours.normalized());
    // (our CSV has 9 decimals of the quaternion, 6 of the sigmas)
    const double sign = q.coeffs().dot(want.coeffs()) < 0 ? -1.0 : 1.0;
    EXPECT_NEAR((sign * q.coeffs() - want.coeffs()).norm(), 0.0, 1e-8) << stamp_text(w[1], w[2]);
    EXPECT_TRUE(near_variance(num(w[8]), num(h, "roll_sigma_deg")));
    EXPECT_TRUE(near_variance(num(w[9]), num(h, "pitch_sigma_deg")));
    EXPECT_TRUE(near_variance(num(w[10]), num(h, "heading_sigma_deg")));
    // The gyro (FLU) is one of our gyro samples (FRD): x kept, y and z negated. Checked where
    // the echo has the samples (see the skip above).
    EXPECT_EQ(num(w[14]), 0.0);  // value known, variance not: all zeros
    if (num(w[1]) + num(w[2]) * 1e-9 >= first_gyro_s + 0.05) {
      ++gyro_checked;
      bool gyro_found = false;
      for (const auto& g : native_gyro) {
        if (near6(num(w[11]), num(g, "rate_radps_x")) &&
            near6(num(w[12]), -num(g, "rate_radps_y")) &&
            near6(num(w[13]), -num(g, "rate_radps_z")))
          gyro_found = true;
      }
      EXPECT_TRUE(gyro_found) << "angular velocity " << w[11] << " " << w[12] << " " << w[13];
    }
    const double a = std::hypot(num(w[15]), num(w[16]), num(w[17]));
    EXPECT_GT(a, 5.0);  // m/s^2 of specific force, not g
    EXPECT_LT(a, 20.0);
  }
  EXPECT_GE(compared, 40) << "Imu stamps not found among the headings'";
  EXPECT_GE(gyro_checked, 10) << "Imu stamps not after the echo's first gyro sample";

  // MagneticField: tesla, FLU, our calibrated samples at their CAN stamps.
  const auto mags = lines_of(cyclone.output(), "mag");
  ASSERT_EQ(mags.size(), 50u);
  compared = 0;
  for (const auto& w : mags) {
    ASSERT_EQ(w.size(), 8u);
    EXPECT_EQ(w[3], "test_imu");
    const Eigen::Vector3d b(num(w[4]), num(w[5]), num(w[6]));
    EXPECT_GT(b.norm(), 20e-6);  // Earth's field is 25-65 uT: these are tesla
    EXPECT_LT(b.norm(), 70e-6);
    const auto it = native_mag.find(stamp_text(w[1], w[2]));
    if (it == native_mag.end()) continue;
    ++compared;
    const Row& m = it->second;
    EXPECT_TRUE(near6(b.x(), num(m, "field_uT_x") * 1e-6)) << b.x();
    EXPECT_TRUE(near6(b.y(), -num(m, "field_uT_y") * 1e-6)) << b.y();
    EXPECT_TRUE(near6(b.z(), -num(m, "field_uT_z") * 1e-6)) << b.z();
  }
  EXPECT_GE(compared, 40) << "MagneticField stamps not found among the calibrated samples'";

  // Heading: roll, pitch, heading in degrees as on ecompass/heading (no declination: magnetic).
  const auto headings = lines_of(cyclone.output(), "heading");
  ASSERT_EQ(headings.size(), 50u);
  compared = 0;
  for (const auto& w : headings) {
    ASSERT_EQ(w.size(), 7u);
    EXPECT_EQ(w[3], "test_imu");
    const auto it = native_heading.find(stamp_text(w[1], w[2]));
    if (it == native_heading.end()) continue;
    ++compared;
    EXPECT_NEAR(num(w[4]), num(it->second, "roll_deg"), 1e-5);
    EXPECT_NEAR(num(w[5]), num(it->second, "pitch_deg"), 1e-5);
    EXPECT_NEAR(num(w[6]), num(it->second, "magnetic_heading_deg"), 1e-5);
  }
  EXPECT_GE(compared, 40) << "heading stamps not found among the headings'";

  // The reader's raw Imu (ecompass echo of a ROS 2 topic): default frame, no orientation, the
  // specific force of the accelerometer sample with the same CAN stamp, in FLU.
  const auto raw_imus = csv_rows(imu_raw->output(), "frame_id");
  ASSERT_GT(raw_imus.size(), 100u) << imu_raw->output();
  compared = 0;
  for (const auto& r : raw_imus) {
    EXPECT_EQ(r.at("frame_id"), "imu_link");
    EXPECT_EQ(num(r, "orientation_cov_xx"), -1.0);
    const auto it = native_accel.find(r.at("stamp_s"));
    if (it == native_accel.end()) continue;
    ++compared;
    EXPECT_TRUE(near6(num(r, "linear_acceleration_x"), num(it->second, "accel_mps2_x")));
    EXPECT_TRUE(near6(num(r, "linear_acceleration_y"), -num(it->second, "accel_mps2_y")));
    EXPECT_TRUE(near6(num(r, "linear_acceleration_z"), -num(it->second, "accel_mps2_z")));
  }
  EXPECT_GT(compared, 100);
  const auto raw_mags = csv_rows(mag_raw->output(), "frame_id");
  const auto native_raw_mag = by_stamp(csv_rows(raw_mag->output(), "sensor_id"));
  ASSERT_GT(raw_mags.size(), 100u) << mag_raw->output();
  compared = 0;
  for (const auto& r : raw_mags) {
    const auto it = native_raw_mag.find(r.at("stamp_s"));
    if (it == native_raw_mag.end()) continue;
    ++compared;
    EXPECT_EQ(r.at("frame_id"), "imu_link");
    EXPECT_TRUE(near6(num(r, "magnetic_field_x_T"), num(it->second, "field_uT_x") * 1e-6));
    EXPECT_TRUE(near6(num(r, "magnetic_field_z_T"), -num(it->second, "field_uT_z") * 1e-6));
  }
  EXPECT_GT(compared, 100);

  // ecompass status: the ROS 2 topics with their types and frames, and the fusion's counters.
  const std::string s = status.output();
  for (const char* want :
       {"rt/ecompass/imu ", "rt/ecompass/mag ", "rt/ecompass/heading ", "rt/ecompass/imu_raw",
        "sensor_msgs/msg/Imu", "geometry_msgs/msg/Vector3Stamped", "test_imu", "ros2_imu="})
    EXPECT_NE(s.find(want), std::string::npos) << want << " not in:\n" << s;
  // The rate is measured between the first and the newest message heard, not over the whole
  // --wait with discovery in it: the calibrated field comes at 100 Hz x speed 2.
  const auto at = s.find("\nrt/ecompass/mag ");
  ASSERT_NE(at, std::string::npos) << s;
  std::istringstream row(s.substr(at + 1));
  std::string topic, type;
  double messages = 0, rate = 0;
  row >> topic >> type >> messages >> rate;
  EXPECT_GT(rate, 150.0) << s;
  EXPECT_LT(rate, 250.0) << s;
}

TEST_F(Ros2Topics, AnUnusableFrameIdIsRefusedNamingTheOption) {
  const auto flag = ecompass::test::run_ecompass({"fusion", "--ros2", "--frame-id", "/imu"}, dir_);
  EXPECT_EQ(flag.status, 2) << flag.output;
  EXPECT_TRUE(flag.printed("--frame-id")) << flag.output;
  std::ofstream(path("bad.yaml")) << "ros2: true\nframe-id: \"imu link\"\n";
  const auto file = ecompass::test::run_ecompass({"reader", "--config", path("bad.yaml")}, dir_);
  EXPECT_EQ(file.status, 2) << file.output;
  EXPECT_TRUE(file.printed("frame-id")) << file.output;
}

}  // namespace
