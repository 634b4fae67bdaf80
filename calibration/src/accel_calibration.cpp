#include "ecompass/calibration/accel_calibration.hpp"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <optional>

#include "ecompass/calibration/algebraic_fit.hpp"
#include "ecompass/calibration/coverage.hpp"
#include "ecompass/calibration/geometric_refinement.hpp"

namespace ecompass::calibration {

namespace {

// Readings that are constant or lie in a plane have no 3-D shape to fit.
bool has_3d_shape(const std::vector<Eigen::Vector3d>& a, const AccelCalibration::Params& p) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& v : a) mean += v;
  mean /= static_cast<double>(a.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& v : a) scatter.noalias() += (v - mean) * (v - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> pca(scatter / static_cast<double>(a.size()));
  const Eigen::Vector3d sd = pca.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  return !(sd[2] < 1e-3 * p.gravity_mps2 || sd[0] < p.min_planarity * sd[2]);
}

// The positive-definite refinement of lowest chi^2 from the Li-Griffiths and sphere first
// guesses, if any.
std::optional<RefinementResult> best_refinement(const std::vector<Eigen::Vector3d>& a, Model model,
                                                int max_iterations) {
  const auto sphere = fit_sphere_linear(a);
  const auto lg = fit_ellipsoid_li_griffiths(a);
  GeometricProblem prob;
  prob.points = &a;
  prob.model = model;
  prob.sigma_unit = 1e-3;
  RefinementOptions opt;
  opt.max_iterations = max_iterations;
  std::optional<RefinementResult> best;
  for (const auto& start : {lg, sphere}) {
    if (!start) continue;
    GeometricEstimate g0;
    g0.ellipsoid = *start;
    if (model != Model::kFull) g0.ellipsoid.w_unit = start->w_unit.diagonal().asDiagonal();
    if (model == Model::kSphere) {
      g0.ellipsoid.w_unit =
          Eigen::Matrix3d::Identity() * std::cbrt(std::max(start->w_unit.determinant(), 1e-300));
    }
    RefinementResult r = refine_geometric(prob, g0, opt);
    if (r.positive_definite && (!best || r.chi2 < best->chi2)) best = r;
  }
  return best;
}

// Fit error, coverage and (scaled) condition number of a refinement.
void add_fit_figures(const std::vector<Eigen::Vector3d>& a, const RefinementResult& best,
                     AccelCalibrationResult& out) {
  const auto& e = best.estimate.ellipsoid;
  out.fit_error_pct = 100.0 * std::sqrt(best.magnitude_ss / static_cast<double>(a.size()));
  std::vector<Eigen::Vector3d> dirs;
  for (const auto& v : a) dirs.push_back(e.w_unit * (v - e.center));
  out.coverage_pct = coverage_percent(dirs);
  const Eigen::VectorXd dscale =
      best.information.diagonal().cwiseMax(1e-300).cwiseSqrt().cwiseInverse();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(dscale.asDiagonal() * best.information *
                                                    dscale.asDiagonal());
  out.condition_number =
      std::sqrt(es.eigenvalues().maxCoeff() / std::max(es.eigenvalues().minCoeff(), 1e-300));
}

}  // namespace

AccelCalibrationResult AccelCalibration::fit(const std::vector<Eigen::Vector3d>& input) const {
  const Params& p = params_;
  AccelCalibrationResult out;
  out.model = p.model == Model::kAuto ? Model::kFull : p.model;
  std::vector<Eigen::Vector3d> a;
  for (const auto& v : input) {
    if (v.allFinite()) a.push_back(v);
  }
  if (a.size() < std::max<std::size_t>(p.min_samples, 10)) {
    out.rejection = Rejection::kTooFewSamples;
    out.reason = fmt::format("too few samples: {} static readings, at least {} needed", a.size(),
                             std::max<std::size_t>(p.min_samples, 10));
    return out;
  }
  if (!has_3d_shape(a, p)) {
    out.rejection = Rejection::kDegenerate;
    out.reason =
        "degenerate: static readings are constant or coplanar; hold the sensor in more "
        "orientations";
    return out;
  }
  const auto best = best_refinement(a, out.model, p.max_iterations);
  if (!best) {
    out.rejection = Rejection::kNotEllipsoid;
    out.reason = "not an ellipsoid: no positive-definite fit";
    return out;
  }
  const auto& e = best->estimate.ellipsoid;
  const double radius = 1.0 / std::cbrt(e.w_unit.determinant());  // raw units
  out.offset_mps2 = e.center;
  out.scale = p.gravity_mps2 * e.w_unit;  // |scale (a - offset)| = g
  add_fit_figures(a, *best, out);
  if (std::abs(radius / p.gravity_mps2 - 1.0) > p.max_scale_error) {
    out.rejection = Rejection::kFieldOutOfRange;
    out.reason = fmt::format(
        "field strength out of range: readings have magnitude {:.3g} m/s^2, expected about {:.3g}",
        radius, p.gravity_mps2);
    return out;
  }
  out.reason =
      fmt::format("{}: fit error {:.3g}%, coverage {:.3g}%, condition {:.3g}", to_string(out.model),
                  out.fit_error_pct, out.coverage_pct, out.condition_number);
  return out;
}

}  // namespace ecompass::calibration
