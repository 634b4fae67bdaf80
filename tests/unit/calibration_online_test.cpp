// OnlineCalibrator (thinning, refits, acceptance, aging, JSON state) and the state file.
#include <gtest/gtest.h>
#include <sched.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>

#include "calibration_sim.hpp"
#include "ecompass/calibration/calibration_state_file.hpp"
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
  for (int i = 1; i < 100; ++i)
    EXPECT_EQ(oc.update(i, m + Eigen::Vector3d(0.01 * i, 0, 0)), OnlineCalibrator::Event::kDropped);
  EXPECT_EQ(oc.progress().samples, 1u);
  EXPECT_EQ(oc.progress().fed, 100u);
  Eigen::Vector3d nan = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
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
  const std::string text = ecompass::calibration::calibrator_state_to_json(oc);
  auto back = ecompass::calibration::calibrator_state_from_json(text, oc.params());
  ASSERT_TRUE(back.has_value()) << back.error();
  EXPECT_EQ(back->buffer().size(), oc.buffer().size());
  EXPECT_EQ(back->progress().refits, oc.progress().refits);
  ASSERT_TRUE(back->has_calibration());
  EXPECT_TRUE(back->current()->fit.calibration.soft_iron.isApprox(
      oc.current()->fit.calibration.soft_iron, 1e-12));
  EXPECT_EQ(back->current()->accepted_ns, oc.current()->accepted_ns);
  EXPECT_EQ(ecompass::calibration::calibrator_state_to_json(*back), text);
}

TEST(OnlineCalibrator, CorruptJsonIsAClearError) {
  for (const std::string bad : {"", "{", "[]", "{\"format\":\"x\"}",
                                "{\"format\":\"ecompass-online-calibrator\",\"version\":1}",
                                "{\"format\":\"ecompass-online-calibrator\",\"version\":1,"
                                "\"samples\":[{\"t_ns\":1,\"mag_uT\":[1,2]}]}"}) {
    const auto loaded = ecompass::calibration::calibrator_state_from_json(bad, {});
    EXPECT_FALSE(loaded.has_value()) << bad;
    EXPECT_FALSE(loaded.error().empty()) << bad;
  }
  OnlineCalibrator oc = feed(default_case(), OnlineCalibrator());
  std::string text = ecompass::calibration::calibrator_state_to_json(oc);
  // A broken key of "current" is named (the message was "key 'current' is malformed").
  const std::string key = "\"accepted_ns\":";
  std::string exponent = text;
  const std::size_t at = exponent.find(key);
  ASSERT_NE(at, std::string::npos) << text.substr(0, 200);
  exponent.replace(at + key.size(),
                   exponent.find_first_of(",\n}", at + key.size()) - at - key.size(), "9e18");
  const auto refused = ecompass::calibration::calibrator_state_from_json(exponent, {});
  ASSERT_FALSE(refused.has_value());
  EXPECT_NE(refused.error().find("current.accepted_ns: expected a whole number"), std::string::npos)
      << refused.error();
  text.resize(text.size() / 2);  // truncated file
  EXPECT_FALSE(ecompass::calibration::calibrator_state_from_json(text, {}).has_value());
}

TEST(CalibrationStateFile, SavesAtomicallyAndLoads) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("ecompass_state_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string path = (dir / "state.json").string();
  std::string msg;
  // Missing: clean start with a message.
  OnlineCalibrator clean = ecompass::calibration::load_calibrator_state(path, {}, msg);
  EXPECT_FALSE(clean.has_calibration());
  EXPECT_NE(msg.find("starting clean"), std::string::npos);

  OnlineCalibrator oc = feed(default_case(), OnlineCalibrator());
  const auto saved = ecompass::calibration::save_calibrator_state(path, oc);
  ASSERT_TRUE(saved) << saved.error();
  // No temporary file left behind.
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir)) files += e.is_regular_file();
  EXPECT_EQ(files, 1);
  OnlineCalibrator back = ecompass::calibration::load_calibrator_state(path, {}, msg);
  EXPECT_EQ(msg, "");
  EXPECT_TRUE(back.has_calibration());
  EXPECT_EQ(ecompass::calibration::calibrator_state_to_json(back),
            ecompass::calibration::calibrator_state_to_json(oc));

  // Corrupt: clean start, message names the path.
  { std::ofstream(path) << "{\"format\": garbage"; }
  OnlineCalibrator after = ecompass::calibration::load_calibrator_state(path, {}, msg);
  EXPECT_FALSE(after.has_calibration());
  EXPECT_NE(msg.find(path), std::string::npos);
  EXPECT_NE(msg.find("starting clean"), std::string::npos);

  // Unwritable location: an error, not a crash.
  EXPECT_FALSE(ecompass::calibration::save_calibrator_state(
      (dir / "no" / "such" / "dir.json").string(), oc));
  fs::remove_all(dir);
}

namespace {

namespace fs = std::filesystem;

// A saved state with one key replaced (nlohmann JSON patch by path).
std::string state_with(const std::string& pointer, const nlohmann::json& value) {
  static const std::string saved =
      ecompass::calibration::calibrator_state_to_json(feed(default_case(), OnlineCalibrator()));
  nlohmann::json j = nlohmann::json::parse(saved);
  j[nlohmann::json::json_pointer(pointer)] = value;
  return j.dump();
}

std::string load_error(const std::string& text) {
  const auto loaded = ecompass::calibration::calibrator_state_from_json(text, {});
  EXPECT_FALSE(loaded.has_value()) << text.substr(0, 200);
  return loaded.error();
}

struct TempDir {
  fs::path dir = fs::temp_directory_path() / ("ecompass_state_v_" + std::to_string(::getpid()));
  TempDir() { fs::create_directories(dir); }
  ~TempDir() { fs::remove_all(dir); }
  std::string path(const std::string& name) const { return (dir / name).string(); }
};

}  // namespace

TEST(CalibrationStateFile, NegativeOrContradictoryCountersAreRefused) {
  EXPECT_NE(load_error(state_with("/accepted", -1)).find("'accepted'"), std::string::npos);
  EXPECT_NE(load_error(state_with("/fed", -5)).find("'fed'"), std::string::npos);
  EXPECT_NE(load_error(state_with("/accepted", 1000000)).find("contradict"), std::string::npos);
}

TEST(CalibrationStateFile, ImplausibleCurrentCalibrationIsRefused) {
  using nlohmann::json;
  const json reflection = {{-1, 0, 0}, {0, -1, 0}, {0, 0, -1}};
  EXPECT_NE(load_error(state_with("/current/soft_iron", reflection)).find("determinant"),
            std::string::npos);
  EXPECT_NE(load_error(state_with("/current/soft_iron", json{{1, 0.3, 0}, {0, 1, 0}, {0, 0, 1}}))
                .find("symmetric"),
            std::string::npos);
  EXPECT_NE(load_error(state_with("/current/field_uT", 0)).find("field_uT"), std::string::npos);
  EXPECT_NE(load_error(state_with("/current/field_uT", 1e200)).find("field_uT"), std::string::npos);
}

// Stamps: a state holds only what came through the live checks and a DDS Stamp (int32 seconds),
// so a stamp before 1970, after 2038-01-19T03:14:07Z (published as a wrapped 1901 time) or more
// than the live input check's 60 s ahead of the host clock cannot be the calibrator's. Named.
TEST(CalibrationStateFile, StampsOutsideTheTimeRulesAreRefusedAndNamed) {
  const std::int64_t last_stamp = 2147483647LL * kSecond + 999999999LL;
  auto error_with = [](const std::string& pointer, const nlohmann::json& value) {
    const auto loaded = calibrator_state_from_json(state_with(pointer, value), {});
    EXPECT_FALSE(loaded.has_value()) << pointer << " = " << value;
    return loaded ? std::string() : loaded.error();
  };
  std::string e = error_with("/current/accepted_ns", -1);
  EXPECT_NE(e.find("current.accepted_ns: -1 ns is before 1970"), std::string::npos) << e;
  e = error_with("/current/accepted_ns", last_stamp + 1);
  EXPECT_NE(e.find("current.accepted_ns"), std::string::npos) << e;
  EXPECT_NE(e.find("after 2038-01-19T03:14:07Z"), std::string::npos) << e;
  e = error_with("/samples/3/t_ns", -20);
  EXPECT_NE(e.find("sample 3 t_ns: -20 ns is before 1970"), std::string::npos) << e;
  e = error_with("/samples/0/t_ns", last_stamp + 1);
  EXPECT_NE(e.find("sample 0 t_ns"), std::string::npos) << e;
  // The last stamp a DDS Stamp holds is taken, and so is a stamp ahead of this host's clock (a
  // computer booted with its clock behind would otherwise lose its calibration at each start).
  EXPECT_TRUE(
      calibrator_state_from_json(state_with("/current/accepted_ns", last_stamp), {}).has_value());
  const std::int64_t ahead = (std::chrono::duration_cast<std::chrono::seconds>(
                                  std::chrono::system_clock::now().time_since_epoch())
                                  .count() +
                              86400) *
                             kSecond;
  EXPECT_TRUE(
      calibrator_state_from_json(state_with("/current/accepted_ns", ahead), {}).has_value());
}

TEST(CalibrationStateFile, AHeadingUncertaintyThatIsNoNumberOfDegreesIsRefused) {
  for (const nlohmann::json& bad : {nlohmann::json(nullptr), nlohmann::json(-0.5),
                                    nlohmann::json(180.5), nlohmann::json(1e300)}) {
    const std::string e = load_error(state_with("/current/heading_uncertainty_deg", bad));
    EXPECT_NE(e.find("heading_uncertainty_deg"), std::string::npos) << bad << ": " << e;
  }
  EXPECT_TRUE(calibrator_state_from_json(state_with("/current/heading_uncertainty_deg", 180.0), {})
                  .has_value());
}

// The live calibrator makes a poor fit current (accepted, graded poor: README's verdict table),
// so a state holding one is legitimate and loads.
TEST(CalibrationStateFile, APoorCurrentCalibrationIsLegitimate) {
  const auto loaded = calibrator_state_from_json(state_with("/current/quality", "poor"), {});
  ASSERT_TRUE(loaded.has_value()) << loaded.error();
  EXPECT_EQ(loaded->current()->fit.quality, Quality::kPoor);
}

// A sphere is hard iron and field strength only: the fit's soft iron is the identity. A sphere
// with any other matrix is not one the calibrator wrote.
TEST(CalibrationStateFile, ASphereWithASoftIronMatrixIsRefused) {
  OnlineCalibrator::Params p;
  p.fit.model = Model::kSphere;
  const OnlineCalibrator sphere = feed(default_case(), OnlineCalibrator(p));
  ASSERT_TRUE(sphere.has_calibration());
  ASSERT_EQ(sphere.current()->fit.model, Model::kSphere);
  EXPECT_LE((sphere.current()->fit.calibration.soft_iron - Eigen::Matrix3d::Identity())
                .cwiseAbs()
                .maxCoeff(),
            1e-12);
  nlohmann::json j = nlohmann::json::parse(calibrator_state_to_json(sphere));
  ASSERT_TRUE(calibrator_state_from_json(j.dump(), p).has_value()) << "a real sphere loads";
  const double a = 1.1;
  for (const nlohmann::json& w :
       {nlohmann::json{{a, 0, 0}, {0, 1 / a, 0}, {0, 0, 1}},    // diagonal, not isotropic
        nlohmann::json{{1, 0.05, 0}, {0.05, 1, 0}, {0, 0, 1}},  // symmetric, not diagonal
        nlohmann::json{{2, 0, 0}, {0, 2, 0}, {0, 0, 2}}}) {     // isotropic but det 8, not 1
    j["current"]["soft_iron"] = w;
    const auto loaded = calibrator_state_from_json(j.dump(), p);
    ASSERT_FALSE(loaded.has_value()) << w;
    EXPECT_NE(loaded.error().find("model sphere with a soft_iron that is not the identity"),
              std::string::npos)
        << loaded.error();
  }
}

TEST(CalibrationStateFile, ANextSlotBeyondTheBufferIsRefused) {
  nlohmann::json j = nlohmann::json::parse(state_with("/next_slot", 0));
  const std::size_t kept = j["samples"].size();
  j["next_slot"] = kept;
  const std::string e = load_error(j.dump());
  EXPECT_NE(e.find("next_slot " + std::to_string(kept)), std::string::npos) << e;
  // "fed" beyond the buffer is no inconsistency: it counts every reading offered, thinned ones
  // too; fewer fed than kept is (already refused).
  EXPECT_TRUE(calibrator_state_from_json(state_with("/fed", 1000000000), {}).has_value());
}

// A fit the calibrator would have to refuse at the next load is not made current live either.
TEST(OnlineCalibrator, AFitWithAnUnboundedHeadingUncertaintyIsNotMadeCurrent) {
  for (const double u :
       {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::quiet_NaN(), 250.0}) {
    OnlineCalibrator oc;
    FitResult r;
    r.rejection = Rejection::kNone;
    r.quality = Quality::kPoor;
    r.model = Model::kSphere;
    r.calibration.field_uT = 50.0;
    r.metrics.heading_uncertainty_deg = u;
    EXPECT_EQ(oc.finish_refit(r, 0), OnlineCalibrator::Event::kRefitKept) << u;
    EXPECT_FALSE(oc.has_calibration()) << u;
    EXPECT_EQ(oc.progress().rejected, 1u);
    EXPECT_NE(oc.progress().last_reason.find("heading uncertainty"), std::string::npos);
  }
}

// A 1 kHz module: white noise of 0.03 uT/sqrt(Hz), the simulator's magnetometer, is 0.95 uT per
// axis at that rate, three times a 100 Hz module's. `hard_iron` and the rotation are a module
// turned through every attitude (yaw 72 deg/s, roll and pitch up to 80 deg) or, with
// turning = false, at rest.
std::vector<Eigen::Vector3d> fast_module(double seconds, bool turning, unsigned seed = 3) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> nd;
  const Eigen::Vector3d h_ned = field_ned(50.0, 60.0);
  const Eigen::Vector3d hard_iron(12.0, -7.0, 20.0);
  std::vector<Eigen::Vector3d> out;
  for (int i = 0; i < static_cast<int>(seconds * 1000); ++i) {
    const double t = i / 1000.0;
    const double roll = turning ? 80.0 * kDegRad * std::sin(2 * M_PI * t / 7.0) : 0.1;
    const double pitch = turning ? 80.0 * kDegRad * std::sin(2 * M_PI * t / 13.0) : -0.2;
    const double yaw = turning ? 2 * M_PI * t / 5.0 : 1.0;
    const Eigen::Vector3d h_body = body_to_ned(roll, pitch, yaw).transpose() * h_ned;
    out.push_back(h_body + hard_iron + 0.95 * draw3(rng, nd));
  }
  return out;
}

TEST(ReadingNoise, EstimatesTheNoiseOfReadingsTakenMillisecondsApart) {
  ReadingNoise noise;
  const auto mag = fast_module(5.0, true);
  for (std::size_t i = 0; i < mag.size(); ++i) {
    noise.update(static_cast<std::int64_t>(i) * kSecond / 1000, mag[i]);
    if (i + 1 < 100) {
      EXPECT_TRUE(std::isnan(noise.sigma_uT())) << "before 100 pairs: " << i;
    }
  }
  // Turning included: at 1 kHz the motion between two readings is 0.1 uT.
  EXPECT_NEAR(noise.sigma_uT(), 0.95, 0.05);
  EXPECT_EQ(noise.pairs(), mag.size() - 1);
}

TEST(ReadingNoise, ReadingsFurtherApartOrNotFiniteAreNotPaired) {
  ReadingNoise noise;
  const auto mag = fast_module(5.0, true);
  // 100 Hz: 10 ms apart, no pair; the estimate would be the motion, not the noise.
  for (std::size_t i = 0; i < mag.size(); ++i)
    noise.update(static_cast<std::int64_t>(i) * kSecond / 100, mag[i]);
  EXPECT_EQ(noise.pairs(), 0u);
  EXPECT_TRUE(std::isnan(noise.sigma_uT()));
  // A non-finite reading (or a stamp that does not increase) breaks the pair.
  const Eigen::Vector3d nan = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  noise.update(0, mag[0]);
  noise.update(1'000'000, nan);
  noise.update(2'000'000, mag[1]);
  noise.update(2'000'000, mag[2]);
  EXPECT_EQ(noise.pairs(), 0u);
}

// At rest, a 1 kHz module's readings differ by noise only: they are near-duplicates, the buffer
// does not fill with noise, nothing is refitted and no calibration is made of it. Before the
// noise was estimated, every reading was kept, the buffer refitted 20 times a second, and the
// noise blob's fit was accepted ("field 12 uT, heading sigma 158 deg").
TEST(OnlineCalibrator, AFastModuleAtRestIsNotRefittedOnItsNoise) {
  OnlineCalibrator oc;
  const auto mag = fast_module(20.0, false);
  for (std::size_t i = 0; i < mag.size(); ++i)
    oc.update(static_cast<std::int64_t>(i) * kSecond / 1000, mag[i]);
  const auto pr = oc.progress();
  EXPECT_NEAR(pr.noise_uT, 0.95, 0.05);
  EXPECT_LT(pr.samples, oc.params().min_samples) << "kept readings of a module at rest";
  EXPECT_EQ(pr.refits, 0u);
  EXPECT_FALSE(oc.has_calibration());
}

// Turning, the same module is calibrated: the buffer spans the motion. Before the noise was
// estimated, nearly every reading was kept, the 600-reading buffer held only the last 0.6 s
// and no fit ever saw more than 1 % of the sphere (poor coverage, no calibration in 60 s).
TEST(OnlineCalibrator, AFastModuleTurningIsCalibrated) {
  OnlineCalibrator oc;
  const auto mag = fast_module(60.0, true);
  for (std::size_t i = 0; i < mag.size(); ++i)
    oc.update(static_cast<std::int64_t>(i) * kSecond / 1000, mag[i]);
  ASSERT_TRUE(oc.has_calibration()) << oc.progress().last_reason;
  const MagCalibration& cal = oc.current()->fit.calibration;
  EXPECT_LT((cal.hard_iron_uT - Eigen::Vector3d(12.0, -7.0, 20.0)).norm(), 1.0);
  EXPECT_NEAR(cal.field_uT, 50.0, 1.0);
  EXPECT_GT(oc.progress().coverage_pct, 40.0);  // of the sphere: roll and pitch stay within 80 deg
}

TEST(CalibrationStateFile, SyntaxErrorNamesLineAndColumn) {
  const std::string error = load_error("{\n  \"format\": garbage\n}");
  EXPECT_NE(error.find("not valid JSON"), std::string::npos) << error;
  EXPECT_NE(error.find("line 2, column"), std::string::npos) << error;
  EXPECT_NE(load_error("{\"format\": 1e999}").find("overflow"), std::string::npos);  // threw before
}

TEST(CalibrationStateFile, CorruptFileIsKeptAsideAndTheCalibratorStartsClean) {
  TempDir t;
  const std::string path = t.path("state.json");
  std::string text =
      ecompass::calibration::calibrator_state_to_json(feed(default_case(), OnlineCalibrator()));
  text.resize(text.size() / 2);  // a save cut short
  { std::ofstream(path) << text; }
  std::string msg;
  const OnlineCalibrator clean = ecompass::calibration::load_calibrator_state(path, {}, msg);
  EXPECT_FALSE(clean.has_calibration());
  EXPECT_EQ(clean.progress().fed, 0u);
  EXPECT_NE(msg.find("corrupt"), std::string::npos) << msg;
  EXPECT_NE(msg.find("starting clean"), std::string::npos) << msg;
  EXPECT_FALSE(fs::exists(path))
      << "the corrupt file must be moved aside, not left to be overwritten";
  std::vector<fs::path> aside;
  for (const auto& e : fs::directory_iterator(t.dir)) aside.push_back(e.path());
  ASSERT_EQ(aside.size(), 1u);
  EXPECT_EQ(aside[0].filename().string().rfind("state.json.corrupt-", 0), 0u) << aside[0];
  EXPECT_NE(msg.find(aside[0].string()), std::string::npos) << msg;
  std::ifstream in(aside[0]);
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(in), {}), text);
}

TEST(CalibrationStateFile, DeviceOrPipeIsNeitherReadEndlesslyNorReplaced) {
  std::string msg;
  const OnlineCalibrator clean = ecompass::calibration::load_calibrator_state("/dev/zero", {}, msg);
  EXPECT_FALSE(clean.has_calibration());
  EXPECT_NE(msg.find("/dev/zero: not a regular file"), std::string::npos) << msg;
  TempDir t;
  const std::string fifo = t.path("state.fifo");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_FALSE(ecompass::calibration::load_calibrator_state(fifo, {}, msg).has_calibration());
  EXPECT_NE(msg.find("not a regular file"), std::string::npos) << msg;
  EXPECT_NE(ecompass::calibration::save_calibrator_state(fifo, OnlineCalibrator())
                .error()
                .find("not a regular file"),
            std::string::npos);
  struct stat st {};
  ASSERT_EQ(::stat(fifo.c_str(), &st), 0);
  EXPECT_TRUE(S_ISFIFO(st.st_mode)) << "the pipe was replaced by the state file";
}

// In a child process with its own mount namespace: a 256 KiB tmpfs, a state saved, the disk
// filled, a second save. Returns "" on success, "SKIP: ..." or a failure description.
std::string full_disk_keeps_previous_state(const std::string& mount_point) {
  if (::unshare(CLONE_NEWNS) != 0)
    return std::string("SKIP: unshare(CLONE_NEWNS): ") + std::strerror(errno);
  if (::mount("none", "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0)
    return std::string("SKIP: making / private: ") + std::strerror(errno);
  if (::mount("tmpfs", mount_point.c_str(), "tmpfs", 0, "size=256k") != 0)
    return std::string("SKIP: mounting a tmpfs: ") + std::strerror(errno);
  const std::string path = mount_point + "/state.json";
  const OnlineCalibrator first = feed(default_case(), OnlineCalibrator());
  if (auto saved = ecompass::calibration::save_calibrator_state(path, first); !saved)
    return "first save failed: " + saved.error();
  const std::string saved = ecompass::calibration::calibrator_state_to_json(first);
  {
    std::ofstream fill(mount_point + "/filler", std::ios::binary);
    const std::string block(4096, 'x');
    while (fill.write(block.data(), static_cast<std::streamsize>(block.size())) && fill.flush()) {
    }
  }
  SimCase more = default_case();
  more.seed = 99;
  const OnlineCalibrator second = feed(more, first, 3600 * kSecond);
  const std::string error = ecompass::calibration::save_calibrator_state(path, second).error();
  if (error.find(path) == std::string::npos || error.find("No space left") == std::string::npos)
    return "a save on a full disk was not reported as such: '" + error + "'";
  std::string msg;
  const OnlineCalibrator back = ecompass::calibration::load_calibrator_state(path, {}, msg);
  if (!msg.empty() || ecompass::calibration::calibrator_state_to_json(back) != saved)
    return "previous state lost: " + msg;
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(mount_point)) files += e.is_regular_file();
  if (files != 2) return "temporary file left behind (" + std::to_string(files) + " files)";
  return {};
}

TEST(CalibrationStateFile, FullDiskIsReportedAndThePreviousStateKept) {
  TempDir t;
  int pipe_fd[2];
  ASSERT_EQ(::pipe(pipe_fd), 0);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::close(pipe_fd[0]);
    const std::string result = full_disk_keeps_previous_state(t.dir.string());
    (void)!::write(pipe_fd[1], result.data(), result.size());
    ::_exit(0);
  }
  ::close(pipe_fd[1]);
  std::string result;
  char buf[512];
  for (ssize_t n; (n = ::read(pipe_fd[0], buf, sizeof buf)) > 0;)
    result.append(buf, static_cast<std::size_t>(n));
  ::close(pipe_fd[0]);
  int status = 0;
  ::waitpid(child, &status, 0);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "child died";
  if (result.rfind("SKIP: ", 0) == 0)
    GTEST_SKIP() << "needs a private mount namespace: " << result.substr(6);
  EXPECT_EQ(result, "");
}
