// Geometric refinement of a magnetometer (or accelerometer) calibration: maximum-likelihood fit
// by Levenberg-Marquardt, as ArduPilot's and PX4's calibrators refine their first guess.
//
// Model: u = W (x - b), W symmetric positive definite ("unit" space: the ellipsoid maps onto the
// unit sphere). Per sample, the residuals are whitened by the expected noise:
//  - reading only:                 r = |u| - 1                       (sigma_unit)
//  - with a gravity direction d:   r_v = u.d - sin(dip)              (vertical component)
//                                  r_h = |u - (u.d) d| - cos(dip)    (horizontal component)
//    which together say "|u| = 1 and the angle between gravity and the field is constant". Their
//    2x2 covariance is sigma_unit^2 I + sigma_down^2 v v^T with v = (cos dip, -sin dip): a tilt
//    error of the gravity direction moves both.
// Parameter vector: [b (3), w (1 sphere | 3 diag | 6 full: xx yy zz yz xz xy), dip (if used)].
#pragma once

#include <Eigen/Core>
#include <Eigen/Dense>
#include <vector>

#include "ecompass/calibration/algebraic_fit.hpp"
#include "ecompass/calibration/calibration_types.hpp"

namespace ecompass::calibration {

struct GeometricProblem {
  const std::vector<Eigen::Vector3d>* points = nullptr;  // raw readings
  // Unit "down" (gravity) direction per point in the sensor frame, or NaN where not known.
  // Null or empty: no dip constraint.
  const std::vector<Eigen::Vector3d>* down = nullptr;
  Model model = Model::kFull;    // kSphere, kDiag or kFull
  bool with_dip = false;         // estimate the dip and use the dip constraint
  double sigma_unit = 1e-2;      // noise of one reading relative to the field (unit space)
  double sigma_down_rad = 2e-3;  // noise of the gravity direction, rad per axis
};

struct GeometricEstimate {
  UnitEllipsoid ellipsoid;
  double dip_rad = 0.0;  // used when with_dip
};

struct RefinementOptions {
  int max_iterations = 50;            // LM iterations
  double relative_tolerance = 1e-10;  // stop when the cost falls by less than this fraction
};

struct RefinementResult {
  GeometricEstimate estimate;
  Eigen::MatrixXd information;  // J^T J of the whitened residuals at the estimate (P x P)
  double chi2 = 0.0;            // sum of squared whitened residuals
  double magnitude_ss = 0.0;    // sum of (|u| - 1)^2 over all points (unwhitened)
  std::size_t rows = 0;         // number of residuals
  int iterations = 0;
  bool converged = false;
  bool positive_definite = true;  // W stayed positive definite
};

// Number of parameters of the problem's model.
int parameter_count(Model model, bool with_dip);

// Packs an estimate into the parameter vector of `model` and back.
Eigen::VectorXd pack_parameters(const GeometricEstimate& e, Model model, bool with_dip);
// du/dtheta of a reading in unit space, u = W (m - b) with ev = m - b, into the first
// parameter_count(model, false) columns of the 3-row `gu` (zeroed first; a dip column stays 0).
void unit_space_jacobian(Model model, const Eigen::Matrix3d& w, const Eigen::Vector3d& ev,
                         Eigen::Ref<Eigen::MatrixXd> gu);
GeometricEstimate unpack_parameters(const Eigen::VectorXd& theta, Model model, bool with_dip);

// Whitened residual vector and information matrix at `e` (no iteration); `gradient` is J^T r.
double evaluate_problem(const GeometricProblem& problem, const GeometricEstimate& e,
                        Eigen::MatrixXd* information, Eigen::VectorXd* gradient,
                        double* magnitude_ss = nullptr);

// Levenberg-Marquardt from `start`.
RefinementResult refine_geometric(const GeometricProblem& problem, const GeometricEstimate& start,
                                  const RefinementOptions& options = {});

}  // namespace ecompass::calibration
