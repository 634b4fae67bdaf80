#include "ecompass/calibration/calibration_check.hpp"

#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <cmath>

namespace ecompass::calibration {

namespace {

std::string check_field(double field_uT, const CalibrationLimits& limits) {
  if (!(field_uT >= limits.min_field_uT && field_uT <= limits.max_field_uT)) {
    return fmt::format("field_uT is {:.6g}: outside the plausible {:g}-{:g} uT", field_uT,
                       limits.min_field_uT, limits.max_field_uT);
  }
  return {};
}

std::string check_hard_iron(const Eigen::Vector3d& b, const CalibrationLimits& limits) {
  for (int i = 0; i < 3; ++i) {
    if (!(std::abs(b[i]) <= limits.max_hard_iron_uT)) {
      return fmt::format("hard_iron_uT[{}] is {:.6g}: beyond +-{:g} uT", i, b[i],
                         limits.max_hard_iron_uT);
    }
  }
  return {};
}

std::string check_soft_iron(const Eigen::Matrix3d& s, const CalibrationLimits& limits) {
  if (!s.allFinite()) return "soft_iron holds a non-finite number";
  const double largest = s.cwiseAbs().maxCoeff();
  if (!(largest <= limits.max_soft_iron_eigenvalue * 3.0)) {
    return fmt::format("soft_iron holds {:.6g}: beyond any plausible soft iron", largest);
  }
  const double asymmetry = (s - s.transpose()).cwiseAbs().maxCoeff();
  if (asymmetry > limits.symmetry_tolerance * largest) {
    return fmt::format(
        "soft_iron is not symmetric (largest |S - S^T| element {:.3g}): the model is a symmetric "
        "matrix",
        asymmetry);
  }
  const double det = s.determinant();
  if (!(det > 0.0)) {
    return fmt::format("soft_iron has determinant {:.6g}: {}", det,
                       det < 0.0 ? "a reflection, it would mirror the heading" : "singular");
  }
  const Eigen::Vector3d ev =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(s, Eigen::EigenvaluesOnly).eigenvalues();
  if (!(ev.minCoeff() > 0.0)) {
    return fmt::format(
        "soft_iron is not positive definite (eigenvalues {:.3g}, {:.3g}, {:.3g}): "
        "it would mirror the heading",
        ev[0], ev[1], ev[2]);
  }
  if (ev.minCoeff() < limits.min_soft_iron_eigenvalue ||
      ev.maxCoeff() > limits.max_soft_iron_eigenvalue) {
    return fmt::format("soft_iron eigenvalues {:.3g}-{:.3g}: outside the plausible {:g}-{:g}",
                       ev.minCoeff(), ev.maxCoeff(), limits.min_soft_iron_eigenvalue,
                       limits.max_soft_iron_eigenvalue);
  }
  if (ev.maxCoeff() > limits.max_soft_iron_condition * ev.minCoeff()) {
    return fmt::format(
        "soft_iron stretches one axis {:.3g} times another: more than the plausible {:g}",
        ev.maxCoeff() / ev.minCoeff(), limits.max_soft_iron_condition);
  }
  return {};
}

}  // namespace

std::string check_calibration(const MagCalibration& cal, const CalibrationLimits& limits) {
  if (auto e = check_field(cal.field_uT, limits); !e.empty()) return e;
  if (auto e = check_hard_iron(cal.hard_iron_uT, limits); !e.empty()) return e;
  return check_soft_iron(cal.soft_iron, limits);
}

}  // namespace ecompass::calibration
