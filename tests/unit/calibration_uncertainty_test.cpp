// Is the predicted heading uncertainty honest on real noise? The eight BROAD recordings
// (tests/data/calibration/broad_NN_frd_every20.csv, CC BY 4.0, README there), each distorted by
// a known hard and soft iron, and simulator cases: the fit's predicted 1-sigma heading error
// against a moving-block bootstrap of the same recording (blocks of consecutive samples keep
// the noise's correlation in time, which a white-noise model misses; Kuensch 1989). Prints the
// figures (calibration/README.md quotes them).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cstdio>
#include <random>

#include "calibration_broad.hpp"
#include "ecompass/calibration/ellipsoid_fit.hpp"

using namespace ecompass::calibration;
using namespace ecompass::calibration::testing;

namespace {

constexpr int kBlockLength =
    40;  // samples: 2.8 s at the excerpts' 14.3 Hz, longer than the residuals' correlation
constexpr int kReplicates = 16;

struct Figures {
  std::string name;
  std::size_t samples = 0;
  std::string model;
  double predicted_deg = 0, block_bootstrap_deg = 0;
  std::string rejected;  // why the fit refused the recording (then no figures)
  double ratio() const { return block_bootstrap_deg / predicted_deg; }
};

// The fit's prediction and the moving-block-bootstrap spread of the same estimator (model fixed
// to the one chosen; replicates without the internal parametric bootstrap, whose bias
// correction shifts but does not spread the estimate).
Figures evaluate(const std::string& name, const std::vector<Eigen::Vector3d>& mag,
                 const std::vector<Eigen::Vector3d>& acc) {
  Figures f;
  f.name = name;
  const FitResult fit = EllipsoidFit().fit(mag, acc);
  if (!fit.accepted()) {
    f.rejected = fit.reason;
    return f;
  }
  f.samples = fit.metrics.samples;
  f.model = to_string(fit.model);
  f.predicted_deg = fit.metrics.heading_uncertainty_deg;
  const double dip = std::isfinite(fit.metrics.dip_deg) ? fit.metrics.dip_deg : 65.0;
  EllipsoidFit::Params p;
  p.model = fit.model;
  p.bootstrap_replicates = 0;
  std::mt19937 rng(7);
  const int n = static_cast<int>(mag.size());
  std::uniform_int_distribution<int> start(0, n - kBlockLength);
  double ss = 0.0;
  int used = 0;
  for (int k = 0; k < kReplicates; ++k) {
    std::vector<Eigen::Vector3d> m, a;
    while (static_cast<int>(m.size()) < n) {
      const int s = start(rng);
      m.insert(m.end(), mag.begin() + s, mag.begin() + s + kBlockLength);
      if (!acc.empty()) a.insert(a.end(), acc.begin() + s, acc.begin() + s + kBlockLength);
    }
    const FitResult r = EllipsoidFit(p).fit(m, a);
    if (!r.accepted()) continue;
    const double e = heading_rms_difference_deg(fit.calibration, r.calibration, dip);
    ss += e * e;
    ++used;
  }
  EXPECT_GE(used, kReplicates / 2) << name;
  f.block_bootstrap_deg = std::sqrt(ss / std::max(used - 1, 1));
  return f;
}

double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(pos);
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

}  // namespace

TEST(CalibrationUncertainty, PredictionCoversTheBlockBootstrapSpreadOnRealNoise) {
  std::vector<Figures> rows;
  std::mt19937 iron_rng(2026);
  for (const char* trial : {"02", "06", "10", "15", "25", "28", "30", "34"}) {
    const Recording r = load_broad(trial);
    ASSERT_GT(r.mag.size(), 2000u) << r.name << ": excerpt missing";
    // A known hard and soft iron, different for each recording.
    const Eigen::Matrix3d a = random_soft_iron(iron_rng);
    std::uniform_real_distribution<double> b(-100.0, 100.0);
    const Eigen::Vector3d hard(b(iron_rng), b(iron_rng), b(iron_rng));
    std::vector<Eigen::Vector3d> distorted;
    for (const auto& m : r.mag) distorted.push_back(a * m + hard);
    rows.push_back(evaluate(r.name, distorted, r.acc));
  }
  for (unsigned seed = 1; seed <= 4; ++seed) {
    SimCase c = random_case(seed, seed % 2 ? Coverage::kSphere : Coverage::kTilt60);
    c.samples = 1500;
    const SimData d = simulate(c);
    rows.push_back(evaluate("simulator " + std::to_string(seed), d.mag, d.accel));
  }
  std::vector<double> ratios;
  std::printf("%-14s %7s %6s %14s %18s %7s\n", "recording", "samples", "model", "predicted deg",
              "block bootstrap deg", "ratio");
  std::size_t broad_evaluated = 0;
  for (const Figures& f : rows) {
    if (!f.rejected.empty()) {
      std::printf("%-14s rejected: %s\n", f.name.c_str(), f.rejected.c_str());
      continue;
    }
    broad_evaluated += f.name.rfind("BROAD", 0) == 0;
    std::printf("%-14s %7zu %6s %14.3f %18.3f %7.2f\n", f.name.c_str(), f.samples, f.model.c_str(),
                f.predicted_deg, f.block_bootstrap_deg, f.ratio());
    ratios.push_back(f.ratio());
  }
  // Trials 10, 15, 25 (translation, shaking, tapping) hardly rotate; 28 and 34 are disturbed by
  // magnets: their rejections are right. The rotating undisturbed ones must be evaluated.
  EXPECT_GE(broad_evaluated, 3u);
  for (const Figures& f : rows) {
    if (f.name == "BROAD 02" || f.name == "BROAD 06") {
      EXPECT_EQ(f.rejected, "") << f.name;
    }
  }
  const double p95 = percentile(ratios, 0.95);
  std::printf("block bootstrap / predicted: median %.2f, 95th percentile %.2f, max %.2f\n",
              percentile(ratios, 0.5), p95, percentile(ratios, 1.0));
  EXPECT_LE(p95, 2.0);
}
