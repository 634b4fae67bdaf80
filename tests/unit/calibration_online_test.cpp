// OnlineCalibrator (thinning, refits, acceptance, aging, JSON state) and the state file.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "calibration_sim.hpp"
#include "calibration_state_file.hpp"
#include "ecompass/calibration/online_calibrator.hpp"

using namespace ecompass::calibration;
using namespace ecompass::calibration::testing;

namespace {

constexpr std::int64_t kSecond = 1000000000;

OnlineCalibrator feed(const SimCase& c, OnlineCalibrator oc, std::int64_t t0 = 0) {
  const SimData d = simulate(c);
  for (std::size_t i = 0; i < d.mag.size(); ++i) {
    oc.update(t0 + static_cast<std::int64_t>(i) * kSecond / 50, d.mag[i], &d.accel[i]);
  }
  return oc;
}

SimCase default_case() {
  SimCase c = random_case(4, Coverage::kSphere);
  c.samples = 1500;
  return c;
}

}  // namespace

TEST(OnlineCalibrator, ThinsNearDuplicates) {
  OnlineCalibrator oc;
  const Eigen::Vector3d m(10, 20, 30);
  EXPECT_EQ(oc.update(0, m), OnlineCalibrator::Event::kKept);
  for (int i = 1; i < 100; ++i) EXPECT_EQ(oc.update(i, m + Eigen::Vector3d(0.01 * i, 0, 0)), OnlineCalibrator::Event::kDropped);
  EXPECT_EQ(oc.progress().samples, 1u);
  EXPECT_EQ(oc.progress().fed, 100u);
  Eigen::Vector3d nan = Eigen::Vector3d::Constant(NAN);
  EXPECT_EQ(oc.update(200, nan), OnlineCalibrator::Event::kDropped);
}

TEST(OnlineCalibrator, BufferIsBoundedAndCalibrates) {
  OnlineCalibrator::Params p;
  p.capacity = 300;
  const SimCase c = default_case();
  OnlineCalibrator oc = feed(c, OnlineCalibrator(p));
  const auto pr = oc.progress();
  EXPECT_LE(pr.samples, 300u);
  EXPECT_GT(pr.refits, 0u);
  ASSERT_TRUE(oc.has_calibration()) << pr.last_reason;
  EXPECT_GT(pr.coverage_pct, 80.0);
  EXPECT_LT(pr.fit_error_pct, 5.0);
  EXPECT_LE(heading_rms_error_deg(oc.current()->fit.calibration, c), 0.3);
  EXPECT_LE(hard_iron_error_pct(oc.current()->fit.calibration, c), 1.5);
}

TEST(OnlineCalibrator, KeepsBetterCalibrationUntilItAges) {
  OnlineCalibrator::Params p;
  p.aging_time_s = 100.0;
  OnlineCalibrator oc = feed(default_case(), OnlineCalibrator(p));
  ASSERT_TRUE(oc.has_calibration());
  const auto t_acc = oc.current()->accepted_ns;
  const double sigma = oc.current()->fit.metrics.heading_uncertainty_deg;
  EXPECT_NEAR(oc.aged_score(t_acc), sigma, 1e-12);
  EXPECT_NEAR(oc.aged_score(t_acc + 100 * kSecond), sigma * std::exp(1.0), 1e-9);

  // A much noisier recording of the same sensor: its fits are worse, so they are not accepted
  // while the current calibration is fresh...
  SimCase noisy = default_case();
  noisy.mag_noise_uT = 3.0;
  noisy.seed = 77;
  noisy.samples = 400;
  const std::size_t accepted_before = oc.progress().accepted;
  OnlineCalibrator fresh = feed(noisy, oc, t_acc + kSecond);
  EXPECT_EQ(fresh.progress().accepted, accepted_before);
  // ...but they replace it once it has aged enough.
  OnlineCalibrator aged = feed(noisy, oc, t_acc + 1000 * kSecond);
  EXPECT_GT(aged.progress().accepted, accepted_before);
}

TEST(OnlineCalibrator, JsonRoundTrip) {
  OnlineCalibrator oc = feed(default_case(), OnlineCalibrator());
  ASSERT_TRUE(oc.has_calibration());
  const std::string text = oc.to_json();
  std::string error;
  auto back = OnlineCalibrator::from_json(text, oc.params(), error);
  ASSERT_TRUE(back.has_value()) << error;
  EXPECT_EQ(back->buffer().size(), oc.buffer().size());
  EXPECT_EQ(back->progress().refits, oc.progress().refits);
  ASSERT_TRUE(back->has_calibration());
  EXPECT_TRUE(back->current()->fit.calibration.soft_iron.isApprox(oc.current()->fit.calibration.soft_iron, 1e-12));
  EXPECT_EQ(back->current()->accepted_ns, oc.current()->accepted_ns);
  EXPECT_EQ(back->to_json(), text);
}

TEST(OnlineCalibrator, CorruptJsonIsAClearError) {
  std::string error;
  for (const std::string bad : {"", "{", "[]", "{\"format\":\"x\"}",
                                "{\"format\":\"ecompass-online-calibrator\",\"version\":1}",
                                "{\"format\":\"ecompass-online-calibrator\",\"version\":1,\"samples\":[{\"t_ns\":1,\"mag_uT\":[1,2]}]}"}) {
    error.clear();
    EXPECT_FALSE(OnlineCalibrator::from_json(bad, {}, error).has_value()) << bad;
    EXPECT_FALSE(error.empty()) << bad;
  }
  OnlineCalibrator oc = feed(default_case(), OnlineCalibrator());
  std::string text = oc.to_json();
  text.resize(text.size() / 2);  // truncated file
  EXPECT_FALSE(OnlineCalibrator::from_json(text, {}, error).has_value());
}

TEST(CalibrationStateFile, SavesAtomicallyAndLoads) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("ecompass_state_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string path = (dir / "state.json").string();
  std::string msg;
  // Missing: clean start with a message.
  OnlineCalibrator clean = ecompass::cli::load_calibrator_state(path, {}, msg);
  EXPECT_FALSE(clean.has_calibration());
  EXPECT_NE(msg.find("starting clean"), std::string::npos);

  OnlineCalibrator oc = feed(default_case(), OnlineCalibrator());
  ASSERT_EQ(ecompass::cli::save_calibrator_state(path, oc), "");
  // No temporary file left behind.
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir)) files += e.is_regular_file();
  EXPECT_EQ(files, 1);
  OnlineCalibrator back = ecompass::cli::load_calibrator_state(path, {}, msg);
  EXPECT_EQ(msg, "");
  EXPECT_TRUE(back.has_calibration());
  EXPECT_EQ(back.to_json(), oc.to_json());

  // Corrupt: clean start, message names the path.
  { std::ofstream(path) << "{\"format\": garbage"; }
  OnlineCalibrator after = ecompass::cli::load_calibrator_state(path, {}, msg);
  EXPECT_FALSE(after.has_calibration());
  EXPECT_NE(msg.find(path), std::string::npos);
  EXPECT_NE(msg.find("starting clean"), std::string::npos);

  // Unwritable location: an error, not a crash.
  EXPECT_NE(ecompass::cli::save_calibrator_state((dir / "no" / "such" / "dir.json").string(), oc), "");
  fs::remove_all(dir);
}
