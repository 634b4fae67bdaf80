#include "ecompass/calibration/ellipsoid_fit.hpp"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <random>

#include "ecompass/calibration/algebraic_fit.hpp"
#include "ecompass/calibration/coverage.hpp"
#include "ecompass/calibration/geometric_refinement.hpp"
#include "ecompass/expected.hpp"
#include "ecompass/median.hpp"
#include "heading_prediction.hpp"

namespace ecompass::calibration {

namespace {

// The fit constrains the dip only through sin(dip) (the unit field's component along gravity),
// so the solver may leave it beyond +-90 deg; dip and 180 deg - dip are the same fit, and only
// the one within [-90, 90] is a dip (what every loader of the result accepts).
double physical_dip(double dip_rad) {
  return std::asin(std::clamp(std::sin(dip_rad), -1.0, 1.0));
}

constexpr double kDeg = M_PI / 180.0;
constexpr std::size_t kMinSamplesFloor =
    10;  // below this no model has enough rows, whatever Params say
constexpr double kMinNoiseFraction =
    1e-5;  // floor of the estimated noise (exact data would weigh infinitely)
constexpr double kMinCosDip = 0.1;             // the gravity-noise estimate divides by cos(dip)
constexpr unsigned kBootstrapSeed = 0x5eed5u;  // fixed: the fit is deterministic

struct Candidate {
  Model model = Model::kFull;
  RefinementResult fit;
  double bic = 0.0;
  double condition = 0.0;
  bool usable = false;
};

// Condition number of the Jacobian after scaling each parameter to unit information:
// sqrt(lambda_max / lambda_min) of D^-1/2 H D^-1/2.
double scaled_condition(const Eigen::MatrixXd& h) {
  const Eigen::VectorXd d = h.diagonal().cwiseMax(1e-300).cwiseSqrt().cwiseInverse();
  const Eigen::MatrixXd hs = d.asDiagonal() * h * d.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(hs);
  const double lo = es.eigenvalues().minCoeff(), hi = es.eigenvalues().maxCoeff();
  if (!(lo > 0.0)) return std::numeric_limits<double>::infinity();
  return std::sqrt(hi / lo);
}

// Initial dip from an estimate: the mean elevation of the calibrated field over gravity.
double initial_dip(const UnitEllipsoid& e, const std::vector<Eigen::Vector3d>& mag,
                   const std::vector<Eigen::Vector3d>& down) {
  double sum = 0.0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < mag.size(); ++i) {
    if (!std::isfinite(down[i].x())) continue;
    const Eigen::Vector3d u = e.w_unit * (mag[i] - e.center);
    sum += std::asin(std::clamp(u.normalized().dot(down[i]), -1.0, 1.0));
    ++n;
  }
  return n ? sum / static_cast<double>(n) : 0.0;
}

// Linear first guess using gravity: the vertical field component is constant, so
// m.d = b.d + k for every sample with a gravity direction d, alongside the sphere rows
// |m|^2 = 2 b.m + c (scaled to uT by 1/(2 r0)). Solves for b, c, k. Works on a band of
// orientations where the plain sphere fit has too little curvature to find the centre.
std::optional<UnitEllipsoid> fit_sphere_with_dip_linear(const std::vector<Eigen::Vector3d>& mag,
                                                        const std::vector<Eigen::Vector3d>& down,
                                                        double r0) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : mag) mean += p;
  mean /= static_cast<double>(mag.size());
  Eigen::Matrix<double, 5, 5> ata = Eigen::Matrix<double, 5, 5>::Zero();
  Eigen::Matrix<double, 5, 1> atb = Eigen::Matrix<double, 5, 1>::Zero();
  const double ws = 1.0 / (2.0 * r0);
  for (std::size_t i = 0; i < mag.size(); ++i) {
    const Eigen::Vector3d x = mag[i] - mean;
    Eigen::Matrix<double, 5, 1> row;
    row << 2 * x.x() * ws, 2 * x.y() * ws, 2 * x.z() * ws, ws, 0.0;
    ata.noalias() += row * row.transpose();
    atb.noalias() += row * (x.squaredNorm() * ws);
    if (std::isfinite(down[i].x())) {
      Eigen::Matrix<double, 5, 1> rd;
      rd << down[i].x(), down[i].y(), down[i].z(), 0.0, 1.0;
      ata.noalias() += rd * rd.transpose();
      atb.noalias() += rd * x.dot(down[i]);
    }
  }
  Eigen::FullPivLU<Eigen::Matrix<double, 5, 5>> lu(ata);
  if (!lu.isInvertible()) return std::nullopt;
  const Eigen::Matrix<double, 5, 1> s = lu.solve(atb);
  const Eigen::Vector3d c = s.head<3>();
  const double r2 = s[3] + c.squaredNorm();
  if (!s.allFinite() || !(r2 > 0.0)) return std::nullopt;
  UnitEllipsoid e;
  e.center = c + mean;
  e.w_unit = Eigen::Matrix3d::Identity() / std::sqrt(r2);
  return e;
}

// Projects a full ellipsoid guess onto a simpler model's parameter space.
UnitEllipsoid project_to(const UnitEllipsoid& e, Model model) {
  UnitEllipsoid out = e;
  if (model == Model::kSphere) {
    out.w_unit = Eigen::Matrix3d::Identity() * std::cbrt(std::max(e.w_unit.determinant(), 1e-300));
  } else if (model == Model::kDiag) {
    out.w_unit = e.w_unit.diagonal().asDiagonal();
  }
  return out;
}

std::string fmt_num(double v) {
  return fmt::format("{:.3g}", v);
}

}  // namespace

double tilt_compensated_heading_deg(const Eigen::Vector3d& m, double roll, double pitch) {
  const double cr = std::cos(roll), sr = std::sin(roll), cp = std::cos(pitch), sp = std::sin(pitch);
  const double xh = m.x() * cp + m.y() * sp * sr + m.z() * sp * cr;
  const double yh = m.y() * cr - m.z() * sr;
  double h = std::atan2(-yh, xh) / kDeg;
  if (h < 0.0) h += 360.0;
  if (h >= 360.0) h -= 360.0;
  return h;
}

namespace {

// The readings one fit works on and what is derived from them before any model is fitted.
struct FitData {
  std::vector<Eigen::Vector3d> mag;   // finite magnetometer readings
  std::vector<Eigen::Vector3d> down;  // unit gravity direction per reading, NaN where unknown
  std::size_t n = 0;
  std::size_t n_down = 0;  // readings with a gravity direction
  bool with_dip = false;   // enough of them for the dip constraint
  // RMS angle of the gravity directions from their mean, deg: how far the sensor tilted (NaN
  // without gravity directions).
  double tilt_spread_deg = std::numeric_limits<double>::quiet_NaN();
  // Principal standard deviations of the readings, ascending, uT: their shape before any fit.
  Eigen::Vector3d spread = Eigen::Vector3d::Zero();
};

// The principal standard deviations (ascending) of the readings about their mean.
Eigen::Vector3d principal_spread(const std::vector<Eigen::Vector3d>& mag) {
  if (mag.empty()) return Eigen::Vector3d::Zero();
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& m : mag) mean += m;
  mean /= static_cast<double>(mag.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& m : mag) scatter.noalias() += (m - mean) * (m - mean).transpose();
  scatter /= static_cast<double>(mag.size());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> pca(scatter);
  return pca.eigenvalues().cwiseMax(0.0).cwiseSqrt();
}

// RMS angle (deg) of the finite unit vectors in `down` from their mean direction.
double tilt_spread_deg(const std::vector<Eigen::Vector3d>& down) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& v : down) {
    if (v.allFinite()) mean += v;
  }
  if (!(mean.norm() > 0.0)) return 90.0;  // directions all around: widely tilted
  mean.normalize();
  double ss = 0.0;
  std::size_t k = 0;
  for (const auto& v : down) {
    if (!v.allFinite()) continue;
    const double angle = std::acos(std::clamp(v.dot(mean), -1.0, 1.0));
    ss += angle * angle;
    ++k;
  }
  return std::sqrt(ss / static_cast<double>(k)) / kDeg;
}

// Stage 1: finite samples; gravity directions from (nearly) static accelerometer readings.
FitData select_samples(const EllipsoidFit::Params& p, const std::vector<Eigen::Vector3d>& mag_in,
                       const std::vector<Eigen::Vector3d>& accel_in) {
  FitData d;
  std::vector<Eigen::Vector3d> acc;
  const bool have_accel_column = p.use_accel && accel_in.size() == mag_in.size();
  for (std::size_t i = 0; i < mag_in.size(); ++i) {
    if (!mag_in[i].allFinite()) continue;
    d.mag.push_back(mag_in[i]);
    acc.push_back(have_accel_column
                      ? accel_in[i]
                      : Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN()));
  }
  d.n = d.mag.size();
  d.down.assign(d.n, Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN()));
  std::vector<double> norms;
  for (const auto& a : acc) {
    if (a.allFinite() && a.norm() > 0.0) norms.push_back(a.norm());
  }
  if (norms.size() >= p.min_accel_samples) {
    const double median = median_of(norms);
    for (std::size_t i = 0; i < d.n; ++i) {
      if (!acc[i].allFinite()) continue;
      const double an = acc[i].norm();
      if (std::abs(an - median) > p.accel_static_tolerance_mps2 || an <= 0.0) continue;
      d.down[i] = -acc[i] / an;  // specific force points up at rest: gravity is its opposite
      ++d.n_down;
    }
  }
  d.with_dip = d.n_down >= p.min_accel_samples;
  if (d.with_dip) d.tilt_spread_deg = tilt_spread_deg(d.down);
  d.spread = principal_spread(d.mag);
  return d;
}

// Stage 2: constant or coplanar readings have no 3-D shape to fit.
Expected<void> check_not_degenerate(const EllipsoidFit::Params& p, const FitData& d) {
  const Eigen::Vector3d& sd = d.spread;
  if (sd[2] < p.min_spread_uT) {
    return Unexpected(
        fmt::format("degenerate: readings are constant (spread {} uT)", fmt_num(sd[2])));
  }
  if (sd[0] < p.min_planarity * sd[2]) {
    return Unexpected(fmt::format(
        "degenerate: readings are nearly coplanar (spread {} uT across the plane, {} uT in it); "
        "tilt the sensor as well as turning it",
        fmt_num(sd[0]), fmt_num(sd[2])));
  }
  return {};
}

// The refinement problem shared by every candidate model, and the first guesses it starts from.
struct FitSetup {
  const FitData* data = nullptr;
  GeometricProblem problem;  // model kFull; noise re-estimated by estimate_noise()
  RefinementOptions options;
  std::vector<std::optional<UnitEllipsoid>> first_guesses;
};

// Stage 3: first guesses (false: not even a sphere fits).
bool make_first_guesses(const EllipsoidFit::Params& p, const FitData& d, FitSetup& s) {
  const auto sphere0 = fit_sphere_linear(d.mag);
  if (!sphere0) return false;
  const double r0 = 1.0 / sphere0->w_unit(0, 0);
  const auto lg = fit_ellipsoid_li_griffiths(d.mag);
  std::optional<UnitEllipsoid> dip0, dot0;
  if (d.with_dip) {
    dip0 = fit_sphere_with_dip_linear(d.mag, d.down, r0);
    dot0 = fit_dot_product_linear(d.mag, d.down);
  }
  s.data = &d;
  s.first_guesses = {dot0, lg, sphere0, dip0};
  s.options.max_iterations = p.max_iterations;
  s.problem.points = &d.mag;
  s.problem.down = &d.down;
  s.problem.model = Model::kFull;
  s.problem.with_dip = d.with_dip;
  s.problem.sigma_unit = p.initial_noise_fraction;
  s.problem.sigma_down_rad = p.accel_noise_mps2 / p.gravity_mps2;
  return true;
}

// Best refinement of `pm` over several first guesses (projected onto its model); false when
// none converged to finite numbers.
bool refine_best(const FitSetup& s, const GeometricProblem& pm,
                 const std::vector<std::optional<UnitEllipsoid>>& starts, RefinementResult& best) {
  bool have = false;
  for (const auto& start : starts) {
    if (!start) continue;
    GeometricEstimate g0;
    g0.ellipsoid = project_to(*start, pm.model);
    if (pm.with_dip) g0.dip_rad = initial_dip(g0.ellipsoid, s.data->mag, s.data->down);
    RefinementResult r = refine_geometric(pm, g0, s.options);
    if (!r.estimate.ellipsoid.w_unit.allFinite() || !std::isfinite(r.chi2)) continue;
    if (!have || (r.positive_definite && !best.positive_definite) ||
        (r.positive_definite == best.positive_definite && r.chi2 < best.chi2)) {
      best = r;
      have = true;
    }
  }
  return have;
}

// Stage 3b: noise of the readings (and of the gravity direction) from the most flexible fit:
// the relative weights of the residuals depend on them, so estimate, then refit.
void estimate_noise(FitSetup& s) {
  const FitData& d = *s.data;
  double sigma_unit = s.problem.sigma_unit;
  RefinementResult full;
  if (refine_best(s, s.problem, s.first_guesses, full)) {
    const double dof =
        std::max<double>(static_cast<double>(d.n) - parameter_count(Model::kFull, d.with_dip), 1.0);
    sigma_unit = std::max(std::sqrt(full.magnitude_ss / dof), kMinNoiseFraction);
    if (d.with_dip) {
      double ss = 0.0;
      std::size_t k = 0;
      const auto& e = full.estimate;
      for (std::size_t i = 0; i < d.n; ++i) {
        if (!std::isfinite(d.down[i].x())) continue;
        const double rv = (e.ellipsoid.w_unit * (d.mag[i] - e.ellipsoid.center)).dot(d.down[i]) -
                          std::sin(e.dip_rad);
        ss += rv * rv;
        ++k;
      }
      // The vertical residual's scatter beyond the reading noise is the gravity direction's.
      const double cd = std::max(std::abs(std::cos(e.dip_rad)), kMinCosDip);
      const double var_a = (ss / static_cast<double>(k) - sigma_unit * sigma_unit) / (cd * cd);
      s.problem.sigma_down_rad =
          std::max(s.problem.sigma_down_rad, std::sqrt(std::max(var_a, 0.0)));
    }
  }
  s.problem.sigma_unit = sigma_unit;
}

// Stage 4: one candidate model, refined from the first guesses and the previous candidate.
Candidate fit_candidate(const EllipsoidFit::Params& p, const FitSetup& s, Model model,
                        const std::optional<UnitEllipsoid>& previous) {
  Candidate c;
  c.model = model;
  GeometricProblem pm = s.problem;
  pm.model = model;
  std::vector<std::optional<UnitEllipsoid>> starts = s.first_guesses;
  starts.insert(starts.begin(), previous);
  if (!refine_best(s, pm, starts, c.fit)) return c;
  c.condition = scaled_condition(c.fit.information);
  c.bic = c.fit.chi2 +
          parameter_count(model, s.data->with_dip) * std::log(static_cast<double>(c.fit.rows));
  c.usable = c.fit.positive_definite && c.condition <= p.max_condition_number;
  return c;
}

// Every model, also when one is forced: a forced model is judged against the one the data
// would choose.
std::vector<Candidate> fit_candidates(const EllipsoidFit::Params& p, const FitSetup& s) {
  std::vector<Candidate> candidates;
  std::optional<UnitEllipsoid> previous;
  for (Model m : {Model::kSphere, Model::kDiag, Model::kFull}) {
    candidates.push_back(fit_candidate(p, s, m, previous));
    if (candidates.back().fit.positive_definite)
      previous = candidates.back().fit.estimate.ellipsoid;
  }
  return candidates;
}

std::string describe(const Candidate& c, std::size_t n) {
  const double rms_pct = 100.0 * std::sqrt(c.fit.magnitude_ss / static_cast<double>(n));
  return fmt::format("{} (fit error {}%, BIC {}, condition {})", to_string(c.model),
                     fmt_num(rms_pct), fmt_num(c.bic), fmt_num(c.condition));
}

// The data's own choice: the lowest BIC among usable candidates; -1 when none is usable.
int lowest_bic(const std::vector<Candidate>& candidates) {
  int best = -1;
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    if (!candidates[i].usable) continue;
    if (best < 0 || candidates[i].bic < candidates[static_cast<std::size_t>(best)].bic)
      best = static_cast<int>(i);
  }
  return best;
}

// Stage 4b, model choice: the forced model, or (auto) the lowest BIC among usable candidates,
// else the last positive-definite one; -1 when that is not positive definite. `why` says why.
int choose_model(const EllipsoidFit::Params& p, const std::vector<Candidate>& candidates,
                 std::size_t n, std::string& why) {
  if (p.model != Model::kAuto) {
    for (std::size_t i = 0; i < candidates.size(); ++i) {
      const Candidate& c = candidates[i];
      if (c.model != p.model) continue;
      if (!c.fit.positive_definite) return -1;
      why = fmt::format("{}: requested{}", describe(c, n), c.usable ? "" : ", poorly conditioned");
      return static_cast<int>(i);
    }
    return -1;
  }
  int chosen = lowest_bic(candidates);
  if (chosen < 0) {
    // Nothing usable: report the least bad positive-definite fit if any.
    for (std::size_t i = 0; i < candidates.size(); ++i) {
      if (candidates[i].fit.positive_definite) chosen = static_cast<int>(i);
    }
    if (chosen >= 0) {
      why = fmt::format("{}: the only positive-definite fit, poorly conditioned",
                        describe(candidates[static_cast<std::size_t>(chosen)], n));
    }
    return chosen;
  }
  why = fmt::format("{}: lowest BIC of",
                    to_string(candidates[static_cast<std::size_t>(chosen)].model));
  for (const auto& c : candidates)
    why += " " + describe(c, n) + (c.usable ? "" : " [unusable]") + ";";
  why.pop_back();
  return chosen;
}

// How well the chosen model describes the readings.
struct ModelCheck {
  // chi2 / dof of the chosen model with the noise of the most flexible fit.
  double birge = 1.0;
  // A forced model simpler than the data's choice, which the BIC refutes: `needed` is the data's
  // choice, `error_deg` the RMS heading difference between the two calibrations.
  bool too_simple = false;
  Model needed = Model::kFull;
  double bic_excess = 0.0;
  double error_deg = 0.0;
};

// Stage 4c: the model-error check, the same for a forced model as for auto's choice.
ModelCheck check_model(const EllipsoidFit::Params& p, const FitData& d,
                       const std::vector<Candidate>& candidates, const Candidate& chosen,
                       const HeadingPrediction& hp) {
  ModelCheck mc;
  const double dof = std::max<double>(
      static_cast<double>(chosen.fit.rows) - parameter_count(chosen.model, d.with_dip), 1.0);
  mc.birge = std::max(1.0, chosen.fit.chi2 / dof);
  const int data_choice = lowest_bic(candidates);
  if (data_choice < 0) return mc;
  const Candidate& needed = candidates[static_cast<std::size_t>(data_choice)];
  mc.needed = needed.model;
  mc.bic_excess = chosen.bic - needed.bic;
  if (parameter_count(chosen.model, d.with_dip) >= parameter_count(needed.model, d.with_dip) ||
      !(mc.bic_excess > p.max_bic_excess)) {
    return mc;
  }
  mc.too_simple = true;
  HeadingPrediction truth = hp;
  truth.model = needed.model;
  truth.estimate = needed.fit.estimate;
  if (d.with_dip) truth.eval_dip_rad = physical_dip(needed.fit.estimate.dip_rad);
  mc.error_deg = heading_rms_difference_deg(truth, chosen.fit.estimate);
  return mc;
}

// Integrated autocorrelation time of a residual sequence in the order the readings came:
// tau = 1 + 2 sum rho_k, summed by Geyer's initial positive sequence (pairs rho_2m + rho_2m+1
// while positive; C. J. Geyer, "Practical Markov chain Monte Carlo", Stat. Sci. 7, 1992).
// White noise gives about 1; disturbances and model misfit that vary slowly along the motion
// give more: n correlated readings carry the information of about n / tau independent ones.
double correlation_time(const std::vector<double>& r, std::size_t max_lag) {
  const std::size_t n = r.size();
  if (n < 4) return 1.0;
  double mean = 0.0;
  for (double v : r) mean += v;
  mean /= static_cast<double>(n);
  double var = 0.0;
  for (double v : r) var += (v - mean) * (v - mean);
  if (!(var > 0.0)) return 1.0;
  auto rho = [&](std::size_t k) {
    double c = 0.0;
    for (std::size_t i = 0; i + k < n; ++i) c += (r[i] - mean) * (r[i + k] - mean);
    return c / var;
  };
  double tau = -1.0;
  for (std::size_t m = 0; 2 * m + 1 < std::min(n, max_lag); ++m) {
    const double pair = (m == 0 ? 1.0 : rho(2 * m)) + rho(2 * m + 1);
    if (!(pair > 0.0)) break;
    tau += 2.0 * pair;
  }
  return std::max(tau, 1.0);
}

// The larger correlation time of the magnitude and (with gravity) vertical-component residuals
// of `e`, lags up to a quarter of the readings.
double residual_correlation_time(const FitData& d, const GeometricEstimate& e) {
  std::vector<double> magnitude, vertical;
  magnitude.reserve(d.n);
  for (std::size_t i = 0; i < d.n; ++i) {
    const Eigen::Vector3d u = e.ellipsoid.w_unit * (d.mag[i] - e.ellipsoid.center);
    magnitude.push_back(u.norm() - 1.0);
    if (d.with_dip && std::isfinite(d.down[i].x()))
      vertical.push_back(u.dot(d.down[i]) - std::sin(e.dip_rad));
  }
  return std::max(correlation_time(magnitude, d.n / 4),
                  correlation_time(vertical, vertical.size() / 4));
}

// Three standard-normal draws in a fixed order. Inside Vector3d(nd(rng), nd(rng), nd(rng)) the
// order is the compiler's (gcc draws z, y, x; clang x, y, z), so the seeded bootstrap gave other
// figures when built with clang. z, y, x keeps the figures of the gcc builds.
Eigen::Vector3d normal3(std::mt19937& rng, std::normal_distribution<double>& nd) {
  const double z = nd(rng);
  const double y = nd(rng);
  const double x = nd(rng);
  return {x, y, z};
}

// Stage 5: parametric bootstrap. The maximum-likelihood fit of a curved model has a bias that
// grows with noise^2 and is amplified when orientations cover only a band. Refit synthetic data
// made from the estimate (same orientations, gravity directions and noise), subtract the mean
// shift (bootstrap bias correction, Efron & Tibshirani 1993, ch. 10) and take the replicates'
// spread into the predicted uncertainty. Seeded: the fit stays deterministic. The replicates'
// noise is white: their spread is scaled by sqrt(tau), the residuals' correlation time. Updates
// `est` and `sigma_heading`.
void bootstrap_correct(const EllipsoidFit::Params& p, const FitSetup& s,
                       const HeadingPrediction& hp, double tau, GeometricEstimate& est,
                       double& sigma_heading) {
  const FitData& d = *s.data;
  const Model model = hp.model;
  std::mt19937 rng(kBootstrapSeed);
  std::normal_distribution<double> nd;
  const Eigen::VectorXd theta = pack_parameters(est, model, d.with_dip);
  std::vector<Eigen::Vector3d> syn_mag(d.n), syn_down(d.n);
  double spread = 0.0;
  int reps_used = 0;
  // Round 1 simulates from the fit, round 2 from the corrected estimate (an iterated bias
  // correction: it solves E[fit(data(theta))] = fitted to second order).
  for (int round = 0; round < p.bootstrap_rounds; ++round) {
    const GeometricEstimate source = est;
    const Eigen::Matrix3d w_inv = source.ellipsoid.w_unit.inverse();
    const double sigma_raw =
        s.problem.sigma_unit / std::cbrt(source.ellipsoid.w_unit.determinant());
    const double sd_dip = std::sin(source.dip_rad), cd_dip = std::cos(source.dip_rad);
    Eigen::VectorXd sum = Eigen::VectorXd::Zero(theta.size());
    std::vector<GeometricEstimate> reps;
    for (int k = 0; k < p.bootstrap_replicates; ++k) {
      for (std::size_t i = 0; i < d.n; ++i) {
        const Eigen::Vector3d u = source.ellipsoid.w_unit * (d.mag[i] - source.ellipsoid.center);
        Eigen::Vector3d u_true = u.normalized();
        syn_down[i] = d.down[i];
        if (std::isfinite(d.down[i].x())) {
          const Eigen::Vector3d hz = u - u.dot(d.down[i]) * d.down[i];
          u_true = sd_dip * d.down[i] + cd_dip * hz.normalized();
          syn_down[i] = (d.down[i] + s.problem.sigma_down_rad * normal3(rng, nd)).normalized();
        }
        syn_mag[i] = w_inv * u_true + source.ellipsoid.center + sigma_raw * normal3(rng, nd);
      }
      GeometricProblem ps = s.problem;
      ps.points = &syn_mag;
      ps.down = &syn_down;
      ps.model = model;
      const RefinementResult r = refine_geometric(ps, source, s.options);
      if (!r.positive_definite) continue;
      reps.push_back(r.estimate);
      sum += pack_parameters(r.estimate, model, d.with_dip);
    }
    if (reps.size() < 2) break;
    const Eigen::VectorXd mean_rep = sum / static_cast<double>(reps.size());
    HeadingPrediction hm = hp;
    hm.estimate = unpack_parameters(mean_rep, model, d.with_dip);
    double ss = 0.0;
    for (const auto& r : reps) {
      const double e = heading_rms_difference_deg(hm, r);
      ss += e * e;
    }
    spread = std::sqrt(tau * ss / static_cast<double>(reps.size() - 1));
    reps_used = static_cast<int>(reps.size());
    const Eigen::VectorXd bias = mean_rep - pack_parameters(source, model, d.with_dip);
    const GeometricEstimate corrected = unpack_parameters(theta - bias, model, d.with_dip);
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(corrected.ellipsoid.w_unit);
    if (!(es.eigenvalues().minCoeff() > 0.0)) break;
    est = corrected;
  }
  if (reps_used >= 2) {
    // Uncertainty: the larger of linearised and replicate spread, inflated for the finite
    // number of replicates, plus the size of the bias correction itself as an allowance for
    // the bias that remains (it is largest exactly where the linearisation is least valid).
    const double kr = static_cast<double>(reps_used);
    const double base = std::sqrt(1.0 + 1.0 / kr) * std::max(sigma_heading, spread);
    const double shift = heading_rms_difference_deg(hp, est);
    sigma_heading = std::sqrt(base * base + shift * shift);
  }
}

// Stage 5b: the calibration and its figures of merit, all of the calibration written (after the
// bias correction): fit_error_pct is RMS(|m_cal| - field_uT) / field_uT of exactly that.
void fill_calibration(const FitData& d, const Candidate& best, const GeometricEstimate& est,
                      double sigma_unit, double sigma_heading, FitResult& result) {
  const double det = est.ellipsoid.w_unit.determinant();
  const double field = 1.0 / std::cbrt(det);
  result.calibration.hard_iron_uT = est.ellipsoid.center;
  result.calibration.soft_iron = field * est.ellipsoid.w_unit;
  result.calibration.field_uT = field;
  FitMetrics& mt = result.metrics;
  mt.field_uT = field;
  double magnitude_ss = 0.0;
  for (const auto& m : d.mag)
    magnitude_ss += std::pow((est.ellipsoid.w_unit * (m - est.ellipsoid.center)).norm() - 1.0, 2);
  mt.fit_error_pct = 100.0 * std::sqrt(magnitude_ss / static_cast<double>(d.n));
  mt.dip_deg =
      d.with_dip ? physical_dip(est.dip_rad) / kDeg : std::numeric_limits<double>::quiet_NaN();
  mt.condition_number = best.condition;
  mt.noise_uT = sigma_unit * field;
  mt.iterations = best.fit.iterations;
  std::vector<Eigen::Vector3d> dirs;
  dirs.reserve(d.n);
  for (const auto& m : d.mag) dirs.push_back(est.ellipsoid.w_unit * (m - est.ellipsoid.center));
  mt.coverage_pct = coverage_percent(dirs);
  mt.heading_uncertainty_deg = sigma_heading;
}

// Stage 6: rejection (named reason) or quality good/poor with a hint. Poor coverage is named
// first when it is the cause: too little motion (little tilt, or no gravity to tell) makes the
// other figures (a field of 1000 uT) meaningless; after a wide motion, a field out of range
// says the readings are disturbed.
void judge(const EllipsoidFit::Params& p, const FitSetup& s, const HeadingPrediction& hp,
           const RefinementResult& best_fit, const ModelCheck& mc, FitResult& result) {
  const FitMetrics& mt = result.metrics;
  const double field = result.calibration.field_uT;
  const bool field_ok = field >= p.min_field_uT && field <= p.max_field_uT;
  const std::string field_text = fmt::format("{} uT fitted, allowed {}-{} uT", fmt_num(field),
                                             fmt_num(p.min_field_uT), fmt_num(p.max_field_uT));
  // Readings close to one plane: the sensor turned about one axis. The accelerometer can miss
  // that on a vehicle, whose braking and cornering tilt the specific force as a tilt would.
  const Eigen::Vector3d& sd = s.data->spread;
  const bool thin = sd[0] < p.flat_planarity * sd[2];
  const bool flat_motion =
      !(s.data->tilt_spread_deg >= p.min_tilt_spread_deg) || thin;  // NaN: unknown, assume so
  if (mt.coverage_pct < p.min_coverage_pct && (field_ok || flat_motion)) {
    result.rejection = Rejection::kPoorCoverage;
    result.reason = fmt::format(
        "poor coverage: {}% of the sphere seen, at least {}% needed{}{}; {}",
        fmt_num(mt.coverage_pct), fmt_num(p.min_coverage_pct),
        field_ok ? "" : " (so the field strength, " + field_text + ", means nothing)",
        thin ? fmt::format("; the readings lie close to one plane ({} uT across it, {} uT in it): "
                           "the sensor turned about one axis",
                           fmt_num(sd[0]), fmt_num(sd[2]))
             : "",
        "turn the sensor through all headings while tilting it");
    return;
  }
  if (!field_ok) {
    result.rejection = Rejection::kFieldOutOfRange;
    result.reason = "field strength out of range: " + field_text;
    if (mt.coverage_pct < p.min_coverage_pct) {
      result.reason += fmt::format(
          "; the sensor tilted widely ({} deg RMS), so the readings are disturbed "
          "(magnets, steel, currents nearby)",
          fmt_num(s.data->tilt_spread_deg));
    }
    return;
  }
  result.rejection = Rejection::kNone;
  const bool uncertain = !(mt.heading_uncertainty_deg <= p.heading_uncertainty_limit_deg);
  const bool misfit = mt.fit_error_pct > p.max_fit_error_pct;
  // The chosen model leaves residuals well above the noise of the most flexible fit, or (forced)
  // the data refute it for a richer model: its covariance cannot account for that model error.
  const bool model_error = mc.birge > p.max_chi2_ratio || mc.too_simple;
  result.quality = (uncertain || misfit || model_error) ? Quality::kPoor : Quality::kGood;
  if (model_error && !misfit && result.model == Model::kFull) {
    result.hint = fmt::format(
        "readings scatter {} times more than the noise even with the full model: move away from "
        "magnetic "
        "disturbances (steel, magnets, currents) and repeat",
        fmt_num(std::sqrt(mc.birge)));
  } else if (mc.too_simple && !misfit) {
    result.hint = fmt::format(
        "the {} model does not describe the readings (the {} model fits them better by BIC {}; the "
        "two differ by {} "
        "deg of heading): use the {} model",
        to_string(result.model), to_string(mc.needed), fmt_num(mc.bic_excess),
        fmt_num(mc.error_deg), to_string(mc.needed));
  } else if (model_error && !misfit) {
    result.hint = fmt::format(
        "the {} model does not describe the readings (residual {} times the noise): use the full "
        "model",
        to_string(result.model), fmt_num(std::sqrt(mc.birge)));
  } else if (uncertain) {
    result.hint = best_motion_hint(hp, best_fit.information, s.problem.sigma_unit,
                                   s.problem.sigma_down_rad, s.data->n);
  } else if (misfit) {
    result.hint =
        "readings scatter more than a sensor's noise: move away from magnetic disturbances "
        "(steel, magnets, currents) and repeat";
  }
}

FitResult rejected(Rejection why, std::string reason, const FitData& d) {
  FitResult r;
  r.quality = Quality::kRejected;
  r.rejection = why;
  r.reason = std::move(reason);
  r.metrics.samples = d.n;
  r.metrics.accel_samples = d.with_dip ? d.n_down : 0;
  return r;
}

}  // namespace

FitResult EllipsoidFit::fit(const std::vector<Eigen::Vector3d>& mag_in,
                            const std::vector<Eigen::Vector3d>& accel_in) const {
  const Params& p = params_;
  const FitData d = select_samples(p, mag_in, accel_in);
  const std::size_t min_needed = std::max<std::size_t>(p.min_samples, kMinSamplesFloor);
  if (d.n < min_needed) {
    return rejected(
        Rejection::kTooFewSamples,
        fmt::format("too few samples: {} finite readings, at least {} needed", d.n, min_needed), d);
  }
  if (auto shaped = check_not_degenerate(p, d); !shaped)
    return rejected(Rejection::kDegenerate, shaped.error(), d);
  FitSetup s;
  if (!make_first_guesses(p, d, s)) {
    return rejected(Rejection::kDegenerate, "degenerate: no sphere fits the readings", d);
  }
  estimate_noise(s);
  const std::vector<Candidate> candidates = fit_candidates(p, s);
  std::string why;
  const int chosen = choose_model(p, candidates, d.n, why);
  if (chosen < 0) {
    FitResult r = rejected(Rejection::kNotEllipsoid,
                           "not an ellipsoid: the fitted quadric is not positive definite", d);
    r.model = candidates.empty() ? p.model : candidates.back().model;
    return r;
  }
  const Candidate& best = candidates[static_cast<std::size_t>(chosen)];
  FitResult result;
  result.quality = Quality::kRejected;
  result.model = best.model;
  result.reason = why;
  result.metrics.samples = d.n;
  result.metrics.accel_samples = d.with_dip ? d.n_down : 0;

  GeometricEstimate est = best.fit.estimate;
  HeadingPrediction hp;
  hp.model = best.model;
  hp.with_dip = d.with_dip;
  hp.estimate = est;
  hp.eval_dip_rad = d.with_dip ? physical_dip(est.dip_rad) : p.assumed_dip_deg * kDeg;
  const ModelCheck mc = check_model(p, d, candidates, best, hp);
  const double tau = residual_correlation_time(d, est);
  hp.covariance_scale = mc.birge * tau;
  double sigma_heading = predicted_heading_sigma_deg(hp, best.fit.information);
  if (p.bootstrap_replicates > 0 && std::isfinite(sigma_heading))
    bootstrap_correct(p, s, hp, tau, est, sigma_heading);
  // A forced model's error against the data's choice is part of its uncertainty.
  sigma_heading = std::hypot(sigma_heading, mc.error_deg);
  fill_calibration(d, best, est, s.problem.sigma_unit, sigma_heading, result);
  hp.estimate = est;
  judge(p, s, hp, best.fit, mc, result);
  return result;
}

}  // namespace ecompass::calibration
