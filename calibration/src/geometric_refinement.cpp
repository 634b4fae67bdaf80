#include "ecompass/calibration/geometric_refinement.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>

namespace ecompass::calibration {

namespace {

constexpr int kMaxParams = 10;
using Row = Eigen::Matrix<double, 1, Eigen::Dynamic, Eigen::RowMajor, 1, kMaxParams>;
using Jac3 = Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, kMaxParams>;

int w_count(Model model) {
  switch (model) {
    case Model::kSphere:
      return 1;
    case Model::kDiag:
      return 3;
    default:
      return 6;
  }
}

bool has_down(const GeometricProblem& p) {
  return p.with_dip && p.down && !p.down->empty();
}

}  // namespace

int parameter_count(Model model, bool with_dip) {
  return 3 + w_count(model) + (with_dip ? 1 : 0);
}

Eigen::VectorXd pack_parameters(const GeometricEstimate& e, Model model, bool with_dip) {
  Eigen::VectorXd t(parameter_count(model, with_dip));
  t.head<3>() = e.ellipsoid.center;
  const Eigen::Matrix3d& w = e.ellipsoid.w_unit;
  switch (model) {
    case Model::kSphere:
      t[3] = std::cbrt(w.determinant());
      break;
    case Model::kDiag:
      t.segment<3>(3) = w.diagonal();
      break;
    default:
      t.segment<3>(3) = w.diagonal();
      t[6] = 0.5 * (w(1, 2) + w(2, 1));
      t[7] = 0.5 * (w(0, 2) + w(2, 0));
      t[8] = 0.5 * (w(0, 1) + w(1, 0));
      break;
  }
  if (with_dip) t[t.size() - 1] = e.dip_rad;
  return t;
}

GeometricEstimate unpack_parameters(const Eigen::VectorXd& t, Model model, bool with_dip) {
  GeometricEstimate e;
  e.ellipsoid.center = t.head<3>();
  Eigen::Matrix3d w = Eigen::Matrix3d::Zero();
  switch (model) {
    case Model::kSphere:
      w.diagonal().setConstant(t[3]);
      break;
    case Model::kDiag:
      w.diagonal() = t.segment<3>(3);
      break;
    default:
      w.diagonal() = t.segment<3>(3);
      w(1, 2) = w(2, 1) = t[6];
      w(0, 2) = w(2, 0) = t[7];
      w(0, 1) = w(1, 0) = t[8];
      break;
  }
  e.ellipsoid.w_unit = w;
  e.dip_rad = with_dip ? t[t.size() - 1] : 0.0;
  return e;
}

namespace {

using Info = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxParams, kMaxParams>;
using Grad = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxParams, 1>;

// What every reading adds to: the whitened cost, its Gauss-Newton information and gradient.
struct Accumulator {
  Info h;
  Grad g;
  double cost = 0.0;
  bool want_j = false;
  void add(const Row& j, double z) {
    h.noalias() += j.transpose() * j;
    g.noalias() += j.transpose() * z;
  }
};

// The noise model shared by the readings: unit-space covariance and the gravity direction's.
struct NoiseModel {
  Eigen::Matrix3d sigma;
  double sigma_trace = 0.0;
  double sa2 = 0.0;           // tilt variance of the gravity direction, rad^2
  double sd = 0.0, cd = 0.0;  // sin and cos of the dip
};

// A reading with a gravity direction d: its vertical and horizontal parts against the dip.
void add_dip_residuals(const Eigen::Vector3d& u, const Eigen::Vector3d& d, const Jac3& gu,
                       const NoiseModel& n, int np, Accumulator& acc) {
  const double s = u.dot(d);
  const Eigen::Vector3d pv = u - s * d;
  const double pn = std::max(pv.norm(), 1e-12);
  const Eigen::Vector3d ph = pv / pn;
  // Second-order bias of a norm under noise: E|p + n| = |p| + n_perp^T Sigma n_perp / (2|p|)
  // for the in-plane direction n_perp normal to p. Left uncorrected it distorts band-limited
  // fits by an error that grows with noise^2 (not averaged away by more samples).
  const Eigen::Vector3d nh = d.cross(ph);
  const double bias_h = nh.dot(n.sigma * nh) / (2.0 * pn);
  const double rv = s - n.sd, rh = pn - n.cd - bias_h;
  // Covariance of (r_v, r_h): reading noise plus the tilt noise of the gravity direction,
  // which moves them along v = (cos dip, -sin dip). Whitened: z = L^-1 r.
  const Eigen::Vector3d sig_d = n.sigma * d;
  const double c11 = d.dot(sig_d) + n.sa2 * n.cd * n.cd;
  const double c12 = ph.dot(sig_d) - n.sa2 * n.cd * n.sd;
  const double c22 = ph.dot(n.sigma * ph) + n.sa2 * n.sd * n.sd;
  const double l11 = std::sqrt(c11), l21 = c12 / l11;
  const double l22 = std::sqrt(std::max(c22 - l21 * l21, 1e-6 * c22));
  const double zv = rv / l11;
  const double zh = (rh - l21 * zv) / l22;
  acc.cost += zv * zv + zh * zh;
  if (!acc.want_j) return;
  Row jv = d.transpose() * gu;
  Row jh = ph.transpose() * gu;
  jv[np - 1] = -n.cd;
  jh[np - 1] = n.sd;
  jv /= l11;
  jh = (jh - l21 * jv) / l22;
  acc.h.noalias() += jv.transpose() * jv;
  acc.h.noalias() += jh.transpose() * jh;
  acc.g.noalias() += jv.transpose() * zv;
  acc.g.noalias() += jh.transpose() * zh;
}

// A reading without a gravity direction: its norm against the unit sphere.
void add_norm_residual(const Eigen::Vector3d& u, double un, const Jac3& gu, const NoiseModel& n,
                       Accumulator& acc) {
  const Eigen::Vector3d uh = u / std::max(un, 1e-12);
  const double var = uh.dot(n.sigma * uh);
  const double inv_s = 1.0 / std::sqrt(var);
  const double bias = (n.sigma_trace - var) / (2.0 * std::max(un, 1e-12));  // as above, in 3-D
  const double z = (un - 1.0 - bias) * inv_s;
  acc.cost += z * z;
  if (acc.want_j) acc.add(uh.transpose() * gu * inv_s, z);
}

}  // namespace

void unit_space_jacobian(Model model, const Eigen::Matrix3d& w, const Eigen::Vector3d& ev,
                         Eigen::Ref<Eigen::MatrixXd> gu) {
  gu.setZero();
  gu.leftCols<3>() = -w;
  switch (model) {
    case Model::kSphere:
      gu.col(3) = ev;
      break;
    case Model::kDiag:
      gu(0, 3) = ev.x();
      gu(1, 4) = ev.y();
      gu(2, 5) = ev.z();
      break;
    default:
      gu(0, 3) = ev.x();
      gu(1, 4) = ev.y();
      gu(2, 5) = ev.z();
      gu(1, 6) = ev.z();
      gu(2, 6) = ev.y();  // yz
      gu(0, 7) = ev.z();
      gu(2, 7) = ev.x();  // xz
      gu(0, 8) = ev.y();
      gu(1, 8) = ev.x();  // xy
      break;
  }
}

double evaluate_problem(const GeometricProblem& problem, const GeometricEstimate& e,
                        Eigen::MatrixXd* information, Eigen::VectorXd* gradient,
                        double* magnitude_ss) {
  const bool dip = has_down(problem);
  const int np = parameter_count(problem.model, problem.with_dip);
  const Eigen::Matrix3d& w = e.ellipsoid.w_unit;
  const Eigen::Vector3d& b = e.ellipsoid.center;
  Accumulator acc{Info::Zero(np, np), Grad::Zero(np), 0.0, information || gradient};

  // Reading noise in unit space: u = W (m - b) with iid noise of sigma_unit * B per raw axis
  // (B = det(W)^-1/3) has covariance sigma_unit^2 (B W)(B W)^T, anisotropic under soft iron.
  NoiseModel noise;
  const double su2 = problem.sigma_unit * problem.sigma_unit;
  noise.sa2 = problem.sigma_down_rad * problem.sigma_down_rad;
  const double field = 1.0 / std::cbrt(std::max(std::abs(w.determinant()), 1e-300));
  const Eigen::Matrix3d sw = field * w;
  noise.sigma = su2 * sw * sw.transpose();
  noise.sigma_trace = noise.sigma.trace();
  noise.sd = std::sin(e.dip_rad);
  noise.cd = std::cos(e.dip_rad);

  Jac3 gu(3, np);  // du/dtheta
  double mag_ss = 0.0;
  const auto& pts = *problem.points;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const Eigen::Vector3d ev = pts[i] - b;
    const Eigen::Vector3d u = w * ev;
    const double un = u.norm();
    mag_ss += (un - 1.0) * (un - 1.0);
    if (acc.want_j) unit_space_jacobian(problem.model, w, ev, gu);
    const Eigen::Vector3d* d = dip ? &(*problem.down)[i] : nullptr;
    if (d && std::isfinite(d->x()))
      add_dip_residuals(u, *d, gu, noise, np, acc);
    else
      add_norm_residual(u, un, gu, noise, acc);
  }
  if (information) *information = acc.h;
  if (gradient) *gradient = acc.g;
  if (magnitude_ss) *magnitude_ss = mag_ss;
  return acc.cost;
}

RefinementResult refine_geometric(const GeometricProblem& problem, const GeometricEstimate& start,
                                  const RefinementOptions& options) {
  const bool with_dip = problem.with_dip;
  Eigen::VectorXd theta = pack_parameters(start, problem.model, with_dip);
  const int np = static_cast<int>(theta.size());
  RefinementResult out;
  Eigen::MatrixXd h;
  Eigen::VectorXd g;
  double cost =
      evaluate_problem(problem, unpack_parameters(theta, problem.model, with_dip), &h, &g);
  double lambda = 1e-4;
  int it = 0;
  for (; it < options.max_iterations; ++it) {
    bool improved = false;
    while (lambda < 1e12) {
      Eigen::MatrixXd a = h;
      a.diagonal() += lambda * h.diagonal().cwiseMax(1e-12);
      const Eigen::VectorXd step = -a.ldlt().solve(g);
      if (!step.allFinite()) {
        lambda *= 10.0;
        continue;
      }
      const Eigen::VectorXd trial = theta + step;
      Eigen::MatrixXd h2;
      Eigen::VectorXd g2;
      const double cost2 =
          evaluate_problem(problem, unpack_parameters(trial, problem.model, with_dip), &h2, &g2);
      if (std::isfinite(cost2) && cost2 <= cost) {
        const double drop = cost - cost2;
        theta = trial;
        h = std::move(h2);
        g = std::move(g2);
        cost = cost2;
        lambda = std::max(lambda / 3.0, 1e-12);
        improved = true;
        if (drop <= options.relative_tolerance * cost) out.converged = true;
        break;
      }
      lambda *= 4.0;
    }
    if (!improved) {
      out.converged = true;  // no descent possible: at a minimum (to numerical precision)
      break;
    }
    if (out.converged) break;
  }
  out.iterations = it + 1;
  out.estimate = unpack_parameters(theta, problem.model, with_dip);
  out.chi2 = evaluate_problem(problem, out.estimate, &out.information, nullptr, &out.magnitude_ss);
  std::size_t rows = 0;
  const bool dip = has_down(problem);
  for (std::size_t i = 0; i < problem.points->size(); ++i) {
    rows += (dip && std::isfinite((*problem.down)[i].x())) ? 2 : 1;
  }
  out.rows = rows;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(out.estimate.ellipsoid.w_unit);
  out.positive_definite = es.eigenvalues().minCoeff() > 0.0;
  (void)np;
  return out;
}

}  // namespace ecompass::calibration
