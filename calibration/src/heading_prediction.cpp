#include "heading_prediction.hpp"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <cmath>
#include <vector>

namespace ecompass::calibration {

namespace {

constexpr double kDeg = M_PI / 180.0;

struct Attitude {
  double roll, pitch, yaw;  // rad
};

Eigen::Matrix3d body_to_ned(const Attitude& a) {
  return (Eigen::AngleAxisd(a.yaw, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(a.pitch, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(a.roll, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

// Roll and pitch each uniform over [-45, 45] deg (midpoints of six 15-deg bins), yaw every 15 deg:
// the same population of orientations the heading error is judged on.
std::vector<Attitude> evaluation_attitudes() {
  std::vector<Attitude> out;
  for (int r = 0; r < 6; ++r) {
    for (int q = 0; q < 6; ++q) {
      for (int y = 0; y < 24; ++y) {
        out.push_back({(-37.5 + 15.0 * r) * kDeg, (-37.5 + 15.0 * q) * kDeg, 15.0 * y * kDeg});
      }
    }
  }
  return out;
}

// Raw reading (in the estimate's own frame) of the field for attitude `a`.
Eigen::Vector3d raw_for(const HeadingPrediction& hp, const Attitude& a) {
  const Eigen::Vector3d h_ned(std::cos(hp.eval_dip_rad), 0.0, std::sin(hp.eval_dip_rad));
  const Eigen::Vector3d h_body = body_to_ned(a).transpose() * h_ned;
  return hp.estimate.ellipsoid.w_unit.ldlt().solve(h_body) + hp.estimate.ellipsoid.center;
}

}  // namespace

double predicted_heading_sigma_deg(const HeadingPrediction& hp,
                                   const Eigen::MatrixXd& information) {
  const int np = static_cast<int>(information.rows());
  if (np == 0) return std::numeric_limits<double>::infinity();
  // Covariance with Jacobi scaling for a well-behaved inverse.
  const Eigen::VectorXd d = information.diagonal().cwiseMax(1e-300).cwiseSqrt().cwiseInverse();
  const Eigen::MatrixXd hs = d.asDiagonal() * information * d.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(hs);
  if (es.info() != Eigen::Success ||
      !(es.eigenvalues().minCoeff() > 1e-14 * es.eigenvalues().maxCoeff())) {
    return std::numeric_limits<double>::infinity();
  }
  const Eigen::MatrixXd cov = hp.covariance_scale * d.asDiagonal() *
                              (es.eigenvectors() * es.eigenvalues().cwiseInverse().asDiagonal() *
                               es.eigenvectors().transpose()) *
                              d.asDiagonal();
  const Eigen::Matrix3d& w = hp.estimate.ellipsoid.w_unit;
  double sum = 0.0;
  const auto atts = evaluation_attitudes();
  Eigen::RowVectorXd jh(np);
  for (const auto& a : atts) {
    const Eigen::Vector3d ev = raw_for(hp, a) - hp.estimate.ellipsoid.center;
    const Eigen::Vector3d u = w * ev;
    // Levelling rows of Ry(pitch) Rx(roll), heading = atan2(-YH, XH).
    const Eigen::Matrix3d lvl = (Eigen::AngleAxisd(a.pitch, Eigen::Vector3d::UnitY()) *
                                 Eigen::AngleAxisd(a.roll, Eigen::Vector3d::UnitX()))
                                    .toRotationMatrix();
    const double xh = lvl.row(0).dot(u), yh = lvl.row(1).dot(u);
    const double r2 = xh * xh + yh * yh;
    const Eigen::RowVector3d dpsi_du = (-xh * lvl.row(1) + yh * lvl.row(0)) / r2;
    // du/dtheta, as in the refinement.
    Eigen::MatrixXd gu = Eigen::MatrixXd::Zero(3, np);
    unit_space_jacobian(hp.model, w, ev, gu);
    jh = dpsi_du * gu;
    sum += jh * cov * jh.transpose();
  }
  return std::sqrt(sum / static_cast<double>(atts.size())) / kDeg;
}

std::string best_motion_hint(const HeadingPrediction& hp, const Eigen::MatrixXd& information,
                             double sigma_unit, double sigma_down_rad, std::size_t samples) {
  struct Motion {
    const char* text;
    std::vector<Attitude> attitudes;
  };
  std::vector<Motion> motions = {
      {"tilt further about the pitch axis (nose up and down, to about 60 deg) while turning", {}},
      {"tilt further about the roll axis (left and right side down, to about 60 deg) while turning",
       {}},
      {"turn the sensor upside down and through all headings", {}},
      {"turn through a full circle of headings", {}},
  };
  for (int y = 0; y < 12; ++y) {
    const double yaw = 30.0 * y * kDeg;
    motions[0].attitudes.push_back({0.0, 60 * kDeg, yaw});
    motions[0].attitudes.push_back({0.0, -60 * kDeg, yaw});
    motions[1].attitudes.push_back({60 * kDeg, 0.0, yaw});
    motions[1].attitudes.push_back({-60 * kDeg, 0.0, yaw});
    motions[2].attitudes.push_back({180 * kDeg, 0.0, yaw});
    motions[3].attitudes.push_back({0.0, 0.0, yaw});
  }
  const double extra = std::max(50.0, static_cast<double>(samples) / 4.0);
  double best_sigma = std::numeric_limits<double>::infinity();
  const char* best_text = motions[0].text;
  for (const auto& m : motions) {
    std::vector<Eigen::Vector3d> pts, down;
    const Eigen::Vector3d down_ned(0, 0, 1);
    for (const auto& a : m.attitudes) {
      pts.push_back(raw_for(hp, a));
      down.push_back(body_to_ned(a).transpose() * down_ned);
    }
    GeometricProblem prob;
    prob.points = &pts;
    prob.down = &down;
    prob.model = hp.model;
    prob.with_dip = hp.with_dip;
    prob.sigma_unit = sigma_unit;
    prob.sigma_down_rad = sigma_down_rad;
    Eigen::MatrixXd h_extra;
    evaluate_problem(prob, hp.estimate, &h_extra, nullptr);
    const Eigen::MatrixXd h = information + h_extra * (extra / static_cast<double>(pts.size()));
    const double s = predicted_heading_sigma_deg(hp, h);
    if (s < best_sigma) {
      best_sigma = s;
      best_text = m.text;
    }
  }
  if (!std::isfinite(best_sigma))
    return "tilt the sensor in every direction while turning it through all headings";
  return fmt::format("{} (predicted heading uncertainty then about {:.2g} deg)", best_text,
                     best_sigma);
}

}  // namespace ecompass::calibration

namespace ecompass::calibration {

double heading_rms_difference_deg(const HeadingPrediction& truth, const GeometricEstimate& other) {
  const auto atts = evaluation_attitudes();
  double ss = 0.0;
  for (const auto& a : atts) {
    const Eigen::Vector3d raw = raw_for(truth, a);
    const Eigen::Vector3d u0 =
        truth.estimate.ellipsoid.w_unit * (raw - truth.estimate.ellipsoid.center);
    const Eigen::Vector3d u1 = other.ellipsoid.w_unit * (raw - other.ellipsoid.center);
    const Eigen::Matrix3d lvl = (Eigen::AngleAxisd(a.pitch, Eigen::Vector3d::UnitY()) *
                                 Eigen::AngleAxisd(a.roll, Eigen::Vector3d::UnitX()))
                                    .toRotationMatrix();
    const Eigen::Vector3d l0 = lvl * u0, l1 = lvl * u1;
    const double e =
        std::remainder(std::atan2(-l1.y(), l1.x()) - std::atan2(-l0.y(), l0.x()), 2.0 * M_PI);
    ss += e * e;
  }
  return std::sqrt(ss / static_cast<double>(atts.size())) / kDeg;
}

}  // namespace ecompass::calibration
