#include "ecompass/calibration/algebraic_fit.hpp"

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <cmath>

namespace ecompass::calibration {

namespace {

// Symmetric square root of a positive-definite matrix; nullopt if not positive definite.
std::optional<Eigen::Matrix3d> sqrt_spd(const Eigen::Matrix3d& m) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(0.5 * (m + m.transpose()));
  if (es.info() != Eigen::Success || !(es.eigenvalues().minCoeff() > 0.0)) return std::nullopt;
  return es.eigenvectors() * es.eigenvalues().cwiseSqrt().asDiagonal() *
         es.eigenvectors().transpose();
}

}  // namespace

std::optional<UnitEllipsoid> fit_sphere_linear(const std::vector<Eigen::Vector3d>& points) {
  if (points.size() < 4) return std::nullopt;
  // Centre the data first: the normal equations stay well conditioned for large offsets.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix4d ata = Eigen::Matrix4d::Zero();
  Eigen::Vector4d atb = Eigen::Vector4d::Zero();
  for (const auto& p : points) {
    const Eigen::Vector3d x = p - mean;
    Eigen::Vector4d row(2.0 * x.x(), 2.0 * x.y(), 2.0 * x.z(), 1.0);
    ata.noalias() += row * row.transpose();
    atb.noalias() += row * x.squaredNorm();
  }
  Eigen::LDLT<Eigen::Matrix4d> ldlt(ata);
  if (ldlt.info() != Eigen::Success) return std::nullopt;
  const Eigen::Vector4d s = ldlt.solve(atb);
  if (!s.allFinite()) return std::nullopt;
  const Eigen::Vector3d c = s.head<3>();
  const double r2 = s[3] + c.squaredNorm();
  if (!(r2 > 0.0)) return std::nullopt;
  UnitEllipsoid e;
  e.center = c + mean;
  e.w_unit = Eigen::Matrix3d::Identity() / std::sqrt(r2);
  return e;
}

std::optional<UnitEllipsoid> fit_ellipsoid_li_griffiths(
    const std::vector<Eigen::Vector3d>& points) {
  if (points.size() < 10) return std::nullopt;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  double ss = 0.0;
  for (const auto& p : points) ss += (p - mean).squaredNorm();
  const double scale = std::sqrt(ss / static_cast<double>(points.size()));
  if (!(scale > 0.0)) return std::nullopt;

  // Scatter matrix S = D^T D of the design rows [x2 y2 z2 2yz 2xz 2xy 2x 2y 2z 1].
  using Matrix10d = Eigen::Matrix<double, 10, 10>;
  using Vector10d = Eigen::Matrix<double, 10, 1>;
  Matrix10d s = Matrix10d::Zero();
  for (const auto& p : points) {
    const Eigen::Vector3d x = (p - mean) / scale;
    Vector10d d;
    d << x.x() * x.x(), x.y() * x.y(), x.z() * x.z(), 2 * x.y() * x.z(), 2 * x.x() * x.z(),
        2 * x.x() * x.y(), 2 * x.x(), 2 * x.y(), 2 * x.z(), 1.0;
    s.selfadjointView<Eigen::Lower>().rankUpdate(d);
  }
  s = s.selfadjointView<Eigen::Lower>();
  const Eigen::Matrix<double, 6, 6> s11 = s.topLeftCorner<6, 6>();
  const Eigen::Matrix<double, 6, 4> s12 = s.topRightCorner<6, 4>();
  const Eigen::Matrix4d s22 = s.bottomRightCorner<4, 4>();
  Eigen::FullPivLU<Eigen::Matrix4d> s22_lu(s22);
  if (!s22_lu.isInvertible()) return std::nullopt;
  const Eigen::Matrix<double, 4, 6> s22_inv_s21 = s22_lu.solve(s12.transpose());

  // Constraint matrix of 4J - I^2 (k = 4).
  constexpr double k = 4.0;
  Eigen::Matrix<double, 6, 6> c1 = Eigen::Matrix<double, 6, 6>::Zero();
  c1.topLeftCorner<3, 3>().setConstant(k / 2.0 - 1.0);
  c1.topLeftCorner<3, 3>().diagonal().setConstant(-1.0);
  c1.bottomRightCorner<3, 3>().diagonal().setConstant(-k);
  const Eigen::Matrix<double, 6, 6> m = c1.inverse() * (s11 - s12 * s22_inv_s21);
  Eigen::EigenSolver<Eigen::Matrix<double, 6, 6>> es(m);
  if (es.info() != Eigen::Success) return std::nullopt;

  // The solution is the eigenvector of the (single) positive eigenvalue with v^T C1 v > 0.
  int best = -1;
  double best_value = 0.0;
  for (int i = 0; i < 6; ++i) {
    const double re = es.eigenvalues()[i].real();
    if (std::abs(es.eigenvalues()[i].imag()) > 1e-9 * std::abs(re) + 1e-300) continue;
    if (re > 0.0 && (best < 0 || re > best_value)) {
      const Eigen::Matrix<double, 6, 1> v = es.eigenvectors().col(i).real();
      if (v.dot(c1 * v) > 0.0) {
        best = i;
        best_value = re;
      }
    }
  }
  if (best < 0) return std::nullopt;
  const Eigen::Matrix<double, 6, 1> v1 = es.eigenvectors().col(best).real();
  const Eigen::Vector4d v2 = -s22_inv_s21 * v1;

  Eigen::Matrix3d a;
  a << v1[0], v1[5], v1[4], v1[5], v1[1], v1[3], v1[4], v1[3], v1[2];
  const Eigen::Vector3d u(v2[0], v2[1], v2[2]);
  const double d = v2[3];
  Eigen::FullPivLU<Eigen::Matrix3d> a_lu(a);
  if (!a_lu.isInvertible()) return std::nullopt;
  const Eigen::Vector3d c = -a_lu.solve(u);
  const double kk = c.dot(a * c) - d;
  if (!(std::abs(kk) > 0.0)) return std::nullopt;
  const auto w = sqrt_spd(a / kk);
  if (!w) return std::nullopt;
  UnitEllipsoid e;
  e.center = mean + scale * c;
  e.w_unit = *w / scale;
  if (!e.center.allFinite() || !e.w_unit.allFinite()) return std::nullopt;
  return e;
}

}  // namespace ecompass::calibration

namespace ecompass::calibration {

std::optional<UnitEllipsoid> fit_dot_product_linear(const std::vector<Eigen::Vector3d>& points,
                                                    const std::vector<Eigen::Vector3d>& down) {
  if (points.size() != down.size()) return std::nullopt;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  std::size_t n = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!std::isfinite(down[i].x())) continue;
    mean += points[i];
    ++n;
  }
  if (n < 10) return std::nullopt;
  mean /= static_cast<double>(n);
  double ss = 0.0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (std::isfinite(down[i].x())) ss += (points[i] - mean).squaredNorm();
  }
  const double scale = std::sqrt(ss / static_cast<double>(n));
  if (!(scale > 0.0)) return std::nullopt;
  using Matrix10d = Eigen::Matrix<double, 10, 10>;
  using Vector10d = Eigen::Matrix<double, 10, 1>;
  Matrix10d s = Matrix10d::Zero();
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d& d = down[i];
    if (!std::isfinite(d.x())) continue;
    const Eigen::Vector3d m = (points[i] - mean) / scale;
    Vector10d r;
    r << d.x() * m.x(), d.y() * m.y(), d.z() * m.z(), d.y() * m.z() + d.z() * m.y(),
        d.x() * m.z() + d.z() * m.x(), d.x() * m.y() + d.y() * m.x(), -d.x(), -d.y(), -d.z(), -1.0;
    s.selfadjointView<Eigen::Lower>().rankUpdate(r);
  }
  s = s.selfadjointView<Eigen::Lower>();
  Eigen::SelfAdjointEigenSolver<Matrix10d> es(s);
  if (es.info() != Eigen::Success) return std::nullopt;
  Vector10d v = es.eigenvectors().col(0);
  Eigen::Matrix3d w;
  w << v[0], v[5], v[4], v[5], v[1], v[3], v[4], v[3], v[2];
  if (w.trace() < 0.0) {
    w = -w;
    v = -v;
  }
  Eigen::FullPivLU<Eigen::Matrix3d> lu(w);
  if (!lu.isInvertible()) return std::nullopt;
  UnitEllipsoid e;
  e.center = mean + scale * lu.solve(Eigen::Vector3d(v[6], v[7], v[8]));
  double sum = 0.0;
  for (const auto& p : points) sum += (w * (p - e.center)).norm();
  sum /= static_cast<double>(points.size());
  if (!(sum > 0.0)) return std::nullopt;
  e.w_unit = w / sum;
  if (!e.center.allFinite() || !e.w_unit.allFinite()) return std::nullopt;
  return e;
}

}  // namespace ecompass::calibration
