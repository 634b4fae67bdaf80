#include "ecompass/calibration/ellipsoid_fit.hpp"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <optional>
#include <random>

#include "ecompass/calibration/algebraic_fit.hpp"
#include "ecompass/calibration/coverage.hpp"
#include "ecompass/calibration/geometric_refinement.hpp"
#include "heading_prediction.hpp"

namespace ecompass::calibration {

namespace {

constexpr double kDeg = M_PI / 180.0;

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

std::string fmt_num(double v) { return fmt::format("{:.3g}", v); }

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

FitResult EllipsoidFit::fit(const std::vector<Eigen::Vector3d>& mag_in,
                            const std::vector<Eigen::Vector3d>& accel_in) const {
  const Params& p = params_;
  FitResult result;
  result.quality = Quality::kRejected;

  // 1. Finite samples, gravity directions from (nearly) static accelerometer readings.
  std::vector<Eigen::Vector3d> mag;
  std::vector<Eigen::Vector3d> acc;
  const bool have_accel_column = p.use_accel && accel_in.size() == mag_in.size();
  for (std::size_t i = 0; i < mag_in.size(); ++i) {
    if (!mag_in[i].allFinite()) continue;
    mag.push_back(mag_in[i]);
    acc.push_back(have_accel_column ? accel_in[i] : Eigen::Vector3d::Constant(NAN));
  }
  const std::size_t n = mag.size();
  result.metrics.samples = n;
  const std::size_t min_needed = std::max<std::size_t>(p.min_samples, 10);
  if (n < min_needed) {
    result.rejection = Rejection::kTooFewSamples;
    result.reason = fmt::format("too few samples: {} finite readings, at least {} needed", n, min_needed);
    return result;
  }
  std::vector<Eigen::Vector3d> down(n, Eigen::Vector3d::Constant(NAN));
  std::size_t n_down = 0;
  {
    std::vector<double> norms;
    for (const auto& a : acc) {
      if (a.allFinite() && a.norm() > 0.0) norms.push_back(a.norm());
    }
    if (norms.size() >= 10) {
      std::nth_element(norms.begin(), norms.begin() + static_cast<long>(norms.size() / 2), norms.end());
      const double median = norms[norms.size() / 2];
      for (std::size_t i = 0; i < n; ++i) {
        if (!acc[i].allFinite()) continue;
        const double an = acc[i].norm();
        if (std::abs(an - median) > p.accel_static_tolerance_mps2 || an <= 0.0) continue;
        down[i] = -acc[i] / an;  // specific force points up at rest: gravity is its opposite
        ++n_down;
      }
    }
  }
  const bool with_dip = n_down >= 10;
  result.metrics.accel_samples = with_dip ? n_down : 0;

  // 2. Degenerate data: constant or coplanar readings.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& m : mag) mean += m;
  mean /= static_cast<double>(n);
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& m : mag) scatter.noalias() += (m - mean) * (m - mean).transpose();
  scatter /= static_cast<double>(n);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> pca(scatter);
  const Eigen::Vector3d sd = pca.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  if (sd[2] < 0.05) {
    result.rejection = Rejection::kDegenerate;
    result.reason = fmt::format("degenerate: readings are constant (spread {} uT)", fmt_num(sd[2]));
    return result;
  }
  if (sd[0] < p.min_planarity * sd[2]) {
    result.rejection = Rejection::kDegenerate;
    result.reason = fmt::format(
        "degenerate: readings are nearly coplanar (spread {} uT across the plane, {} uT in it); "
        "tilt the sensor as well as turning it",
        fmt_num(sd[0]), fmt_num(sd[2]));
    return result;
  }

  // 3. First guesses.
  const auto sphere0 = fit_sphere_linear(mag);
  if (!sphere0) {
    result.rejection = Rejection::kDegenerate;
    result.reason = "degenerate: no sphere fits the readings";
    return result;
  }
  const double r0 = 1.0 / sphere0->w_unit(0, 0);
  const auto lg = fit_ellipsoid_li_griffiths(mag);
  std::optional<UnitEllipsoid> dip0, dot0;
  if (with_dip) {
    dip0 = fit_sphere_with_dip_linear(mag, down, r0);
    dot0 = fit_dot_product_linear(mag, down);
  }
  const std::vector<std::optional<UnitEllipsoid>> first_guesses = {dot0, lg, sphere0, dip0};

  RefinementOptions ropt;
  ropt.max_iterations = p.max_iterations;

  GeometricProblem prob;
  prob.points = &mag;
  prob.down = &down;
  prob.model = Model::kFull;
  prob.with_dip = with_dip;
  prob.sigma_unit = 0.01;
  prob.sigma_down_rad = p.accel_noise_mps2 / p.gravity_mps2;

  // Best refinement of `pm` over several first guesses (projected onto its model).
  auto refine_best = [&](const GeometricProblem& pm, const std::vector<std::optional<UnitEllipsoid>>& starts) {
    RefinementResult best;
    bool have = false;
    for (const auto& start : starts) {
      if (!start) continue;
      GeometricEstimate g0;
      g0.ellipsoid = project_to(*start, pm.model);
      if (pm.with_dip) g0.dip_rad = initial_dip(g0.ellipsoid, mag, down);
      RefinementResult r = refine_geometric(pm, g0, ropt);
      if (!r.estimate.ellipsoid.w_unit.allFinite() || !std::isfinite(r.chi2)) continue;
      if (!have || (r.positive_definite && !best.positive_definite) ||
          (r.positive_definite == best.positive_definite && r.chi2 < best.chi2)) {
        best = r;
        have = true;
      }
    }
    return std::make_pair(have, best);
  };

  // Noise of the readings (and of the gravity direction), from the most flexible fit: the
  // relative weights of the residuals depend on them, so estimate, then refit below.
  double sigma_unit = 0.01;
  {
    auto [have, full] = refine_best(prob, first_guesses);
    if (have) {
      const double dof = std::max<double>(static_cast<double>(n) - parameter_count(Model::kFull, with_dip), 1.0);
      sigma_unit = std::max(std::sqrt(full.magnitude_ss / dof), 1e-5);
      if (with_dip) {
        double ss = 0.0;
        std::size_t k = 0;
        const auto& e = full.estimate;
        for (std::size_t i = 0; i < n; ++i) {
          if (!std::isfinite(down[i].x())) continue;
          const double rv =
              (e.ellipsoid.w_unit * (mag[i] - e.ellipsoid.center)).dot(down[i]) - std::sin(e.dip_rad);
          ss += rv * rv;
          ++k;
        }
        const double cd = std::max(std::abs(std::cos(e.dip_rad)), 0.1);
        const double var_a = (ss / static_cast<double>(k) - sigma_unit * sigma_unit) / (cd * cd);
        prob.sigma_down_rad = std::max(prob.sigma_down_rad, std::sqrt(std::max(var_a, 0.0)));
      }
    }
  }
  prob.sigma_unit = sigma_unit;

  // 4. Candidates.
  std::vector<Model> models;
  if (p.model == Model::kAuto) {
    models = {Model::kSphere, Model::kDiag, Model::kFull};
  } else {
    models = {p.model};
  }
  auto fit_model = [&](Model model, const std::optional<UnitEllipsoid>& previous) {
    Candidate c;
    c.model = model;
    GeometricProblem pm = prob;
    pm.model = model;
    std::vector<std::optional<UnitEllipsoid>> starts = first_guesses;
    starts.insert(starts.begin(), previous);
    auto [have, r] = refine_best(pm, starts);
    c.fit = r;
    if (!have) return c;
    c.condition = scaled_condition(c.fit.information);
    c.bic = c.fit.chi2 + parameter_count(model, with_dip) * std::log(static_cast<double>(c.fit.rows));
    c.usable = c.fit.positive_definite && c.condition <= p.max_condition_number;
    return c;
  };
  std::vector<Candidate> candidates;
  std::optional<UnitEllipsoid> previous;
  for (Model m : models) {
    candidates.push_back(fit_model(m, previous));
    if (candidates.back().fit.positive_definite) previous = candidates.back().fit.estimate.ellipsoid;
  }

  // Model choice.
  int chosen = -1;
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    if (!candidates[i].usable) continue;
    if (chosen < 0 || candidates[i].bic < candidates[static_cast<std::size_t>(chosen)].bic) chosen = static_cast<int>(i);
  }
  std::string why;
  auto describe = [&](const Candidate& c) {
    const double rms_pct = 100.0 * std::sqrt(c.fit.magnitude_ss / static_cast<double>(n));
    return fmt::format("{} (fit error {}%, BIC {}, condition {})", to_string(c.model), fmt_num(rms_pct),
                       fmt_num(c.bic), fmt_num(c.condition));
  };
  if (chosen < 0) {
    // Nothing usable: report the least bad positive-definite fit if any, else reject.
    for (std::size_t i = 0; i < candidates.size(); ++i) {
      if (candidates[i].fit.positive_definite) chosen = static_cast<int>(i);
    }
    if (chosen < 0) {
      result.rejection = Rejection::kNotEllipsoid;
      result.model = candidates.empty() ? p.model : candidates.back().model;
      result.reason = "not an ellipsoid: the fitted quadric is not positive definite";
      return result;
    }
    why = fmt::format("{}: the only positive-definite fit, poorly conditioned", describe(candidates[static_cast<std::size_t>(chosen)]));
  } else if (p.model != Model::kAuto) {
    why = fmt::format("{}: requested", describe(candidates[static_cast<std::size_t>(chosen)]));
  } else {
    why = fmt::format("{}: lowest BIC of", to_string(candidates[static_cast<std::size_t>(chosen)].model));
    for (const auto& c : candidates) why += " " + describe(c) + (c.usable ? "" : " [unusable]") + ";";
    why.pop_back();
  }
  const Candidate& best = candidates[static_cast<std::size_t>(chosen)];
  result.model = best.model;
  GeometricEstimate est = best.fit.estimate;
  const int np = parameter_count(best.model, with_dip);
  const double dof = std::max<double>(static_cast<double>(best.fit.rows) - np, 1.0);
  const double birge = std::max(1.0, best.fit.chi2 / dof);
  HeadingPrediction hp;
  hp.model = best.model;
  hp.with_dip = with_dip;
  hp.estimate = est;
  hp.eval_dip_rad = with_dip ? est.dip_rad : p.assumed_dip_deg * kDeg;
  hp.covariance_scale = birge;
  double sigma_heading = predicted_heading_sigma_deg(hp, best.fit.information);

  // Parametric bootstrap: the maximum-likelihood fit of a curved model has a bias that grows
  // with noise^2 and is amplified when orientations cover only a band. Refit synthetic data made
  // from the estimate (same orientations, gravity directions and noise), subtract the mean shift
  // (bootstrap bias correction, Efron & Tibshirani 1993, ch. 10) and take the replicates' spread
  // into the predicted uncertainty. Seeded: the fit stays deterministic.
  if (p.bootstrap_replicates > 0 && std::isfinite(sigma_heading)) {
    std::mt19937 rng(0x5eed5u);
    std::normal_distribution<double> nd;
    const GeometricEstimate fitted = est;
    const Eigen::VectorXd theta = pack_parameters(fitted, best.model, with_dip);
    std::vector<Eigen::Vector3d> syn_mag(n), syn_down(n);
    double spread = 0.0;
    int reps_used = 0;
    // Round 1 simulates from the fit, round 2 from the corrected estimate (an iterated bias
    // correction: it solves E[fit(data(theta))] = fitted to second order).
    for (int round = 0; round < p.bootstrap_rounds; ++round) {
      const GeometricEstimate source = est;
      const Eigen::Matrix3d w_inv = source.ellipsoid.w_unit.inverse();
      const double sigma_raw = sigma_unit / std::cbrt(source.ellipsoid.w_unit.determinant());
      const double sd_dip = std::sin(source.dip_rad), cd_dip = std::cos(source.dip_rad);
      Eigen::VectorXd sum = Eigen::VectorXd::Zero(theta.size());
      std::vector<GeometricEstimate> reps;
      for (int k = 0; k < p.bootstrap_replicates; ++k) {
        for (std::size_t i = 0; i < n; ++i) {
          const Eigen::Vector3d u = source.ellipsoid.w_unit * (mag[i] - source.ellipsoid.center);
          Eigen::Vector3d u_true = u.normalized();
          syn_down[i] = down[i];
          if (std::isfinite(down[i].x())) {
            const Eigen::Vector3d hz = u - u.dot(down[i]) * down[i];
            u_true = sd_dip * down[i] + cd_dip * hz.normalized();
            syn_down[i] = (down[i] + prob.sigma_down_rad * Eigen::Vector3d(nd(rng), nd(rng), nd(rng))).normalized();
          }
          syn_mag[i] = w_inv * u_true + source.ellipsoid.center + sigma_raw * Eigen::Vector3d(nd(rng), nd(rng), nd(rng));
        }
        GeometricProblem ps = prob;
        ps.points = &syn_mag;
        ps.down = &syn_down;
        ps.model = best.model;
        const RefinementResult r = refine_geometric(ps, source, ropt);
        if (!r.positive_definite) continue;
        reps.push_back(r.estimate);
        sum += pack_parameters(r.estimate, best.model, with_dip);
      }
      if (reps.size() < 2) break;
      const Eigen::VectorXd mean_rep = sum / static_cast<double>(reps.size());
      HeadingPrediction hm = hp;
      hm.estimate = unpack_parameters(mean_rep, best.model, with_dip);
      double ss = 0.0;
      for (const auto& r : reps) {
        const double e = heading_rms_difference_deg(hm, r);
        ss += e * e;
      }
      spread = std::sqrt(ss / static_cast<double>(reps.size() - 1));
      reps_used = static_cast<int>(reps.size());
      const Eigen::VectorXd bias = mean_rep - pack_parameters(source, best.model, with_dip);
      const GeometricEstimate corrected = unpack_parameters(theta - bias, best.model, with_dip);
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

  // 5. Calibration and metrics.
  const double det = est.ellipsoid.w_unit.determinant();
  const double field = 1.0 / std::cbrt(det);
  result.calibration.hard_iron_uT = est.ellipsoid.center;
  result.calibration.soft_iron = field * est.ellipsoid.w_unit;
  result.calibration.field_uT = field;
  FitMetrics& mt = result.metrics;
  mt.field_uT = field;
  mt.fit_error_pct = 100.0 * std::sqrt(best.fit.magnitude_ss / static_cast<double>(n));
  mt.dip_deg = with_dip ? est.dip_rad / kDeg : std::numeric_limits<double>::quiet_NaN();
  mt.condition_number = best.condition;
  mt.noise_uT = sigma_unit * field;
  mt.iterations = best.fit.iterations;
  {
    std::vector<Eigen::Vector3d> dirs;
    dirs.reserve(n);
    for (const auto& m : mag) dirs.push_back(est.ellipsoid.w_unit * (m - est.ellipsoid.center));
    mt.coverage_pct = coverage_percent(dirs);
  }
  hp.estimate = est;
  mt.heading_uncertainty_deg = sigma_heading;

  // 6. Rejections and quality.
  result.reason = why;
  if (!(field >= p.min_field_uT && field <= p.max_field_uT)) {
    result.rejection = Rejection::kFieldOutOfRange;
    result.reason = fmt::format("field strength out of range: {} uT fitted, allowed {}-{} uT", fmt_num(field),
                                fmt_num(p.min_field_uT), fmt_num(p.max_field_uT));
    return result;
  }
  if (mt.coverage_pct < p.min_coverage_pct) {
    result.rejection = Rejection::kPoorCoverage;
    result.reason = fmt::format("poor coverage: {}% of the sphere seen, at least {}% needed; {}",
                                fmt_num(mt.coverage_pct), fmt_num(p.min_coverage_pct),
                                "turn the sensor through all headings while tilting it");
    return result;
  }
  result.rejection = Rejection::kNone;
  const bool uncertain = !(mt.heading_uncertainty_deg <= p.heading_uncertainty_limit_deg);
  const bool misfit = mt.fit_error_pct > p.max_fit_error_pct;
  // The chosen model leaves residuals well above the noise of the most flexible fit (a forced
  // simpler model on soft-iron data): its covariance cannot account for that model error.
  const bool model_error = birge > p.max_chi2_ratio;
  result.quality = (uncertain || misfit || model_error) ? Quality::kPoor : Quality::kGood;
  if (model_error && !misfit) {
    result.hint = fmt::format(
        "the {} model does not describe the readings (residual {} times the noise): use the full model",
        to_string(best.model), fmt_num(std::sqrt(birge)));
  } else if (uncertain) {
    result.hint = best_motion_hint(hp, best.fit.information, prob.sigma_unit, prob.sigma_down_rad, n);
  } else if (misfit) {
    result.hint = "readings scatter more than a sensor's noise: move away from magnetic disturbances "
                  "(steel, magnets, currents) and repeat";
  }
  return result;
}

}  // namespace ecompass::calibration
