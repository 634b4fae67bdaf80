// Predicted heading error of a calibration from its parameter covariance (internal).
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <string>

#include "ecompass/calibration/geometric_refinement.hpp"

namespace ecompass::calibration {

struct HeadingPrediction {
  Model model = Model::kFull;
  bool with_dip = false;
  GeometricEstimate estimate;
  double eval_dip_rad = 0.0;      // dip of the field used to build the evaluation orientations
  double covariance_scale = 1.0;  // multiplies the inverse information (Birge ratio >= 1)
};

// 1-sigma heading error (deg), RMS over yaw 0..345 deg and roll, pitch uniform in +-45 deg,
// of the linearised error J_heading * dtheta with cov(dtheta) = scale * information^-1.
// Infinite when the information matrix is singular.
double predicted_heading_sigma_deg(const HeadingPrediction& hp, const Eigen::MatrixXd& information);

// The motion whose extra samples (a quarter as many as `samples`, at least 50) would shrink the
// predicted heading error most, as a sentence for the user.
std::string best_motion_hint(const HeadingPrediction& hp, const Eigen::MatrixXd& information,
                             double sigma_unit, double sigma_down_rad, std::size_t samples);

}  // namespace ecompass::calibration

namespace ecompass::calibration {

// RMS heading difference (deg) over the same orientations between the calibration `truth` (with
// its eval dip) and `other`, for readings generated from `truth`.
double heading_rms_difference_deg(const HeadingPrediction& truth, const GeometricEstimate& other);

}  // namespace ecompass::calibration
