// Value types shared by the magnetometer and accelerometer calibrations.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <limits>
#include <string>

namespace ecompass::calibration {

// The distortion model fitted to the raw readings (parameter counts as NXP names them:
// offset + field strength, + 3 diagonal scales, + 6 symmetric soft-iron terms).
enum class Model {
  kAuto,    // choose from the data (EllipsoidFit::Params explains the rule)
  kSphere,  // 4 parameters: hard iron and field strength, soft iron = identity
  kDiag,    // 7 parameters: hard iron, axis scales (soft iron diagonal), field strength
  kFull,    // 10 parameters: hard iron, symmetric soft iron, field strength
};

// Why a fit was refused. kNone means it was accepted (its quality may still be poor).
enum class Rejection {
  kNone,
  kTooFewSamples,    // fewer than Params::min_samples finite samples
  kDegenerate,       // constant or (nearly) coplanar readings: no 3-D shape to fit
  kNotEllipsoid,     // the fitted quadric is not an ellipsoid
  kFieldOutOfRange,  // fitted field strength outside [min_field_uT, max_field_uT]
  kPoorCoverage,     // the readings cover too little of the sphere
};

enum class Quality {
  kGood,      // accepted, predicted heading uncertainty within the limit
  kPoor,      // accepted but poorly determined: use with care (see hint)
  kRejected,  // no calibration (see Rejection)
};

const char* to_string(Model m);      // "auto", "sphere", "diag", "full"
const char* to_string(Rejection r);  // "none", "too few samples", "degenerate", ...
const char* to_string(Quality q);    // "good", "poor", "rejected"
// Parses "auto|sphere|diag|full"; returns false for anything else.
bool parse_model(const std::string& text, Model& out);

// The correction: m_cal = soft_iron * (m_raw - hard_iron_uT), with |m_cal| = field_uT.
struct MagCalibration {
  Eigen::Vector3d hard_iron_uT = Eigen::Vector3d::Zero();
  Eigen::Matrix3d soft_iron = Eigen::Matrix3d::Identity();
  double field_uT = std::numeric_limits<double>::quiet_NaN();

  Eigen::Vector3d apply(const Eigen::Vector3d& raw_uT) const {
    return soft_iron * (raw_uT - hard_iron_uT);
  }
};

// Figures of merit of one fit.
struct FitMetrics {
  std::size_t samples = 0;        // samples used
  std::size_t accel_samples = 0;  // of which with a usable accelerometer reading
  double fit_error_pct = std::numeric_limits<double>::quiet_NaN();  // RMS(|m_cal| - B) / B, %
  double coverage_pct = 0.0;  // equal-area sphere bins hit by calibrated directions, %
  double field_uT = std::numeric_limits<double>::quiet_NaN();  // B
  double dip_deg = std::numeric_limits<double>::quiet_NaN();   // NaN without accelerometer
  double condition_number =
      std::numeric_limits<double>::quiet_NaN();                // of the scaled normal matrix
  double noise_uT = std::numeric_limits<double>::quiet_NaN();  // estimated reading noise, 1 sigma
  // 1-sigma heading error this calibration is predicted to cause (deg), RMS over orientations up
  // to 45 deg tilt, from the parameter covariance.
  double heading_uncertainty_deg = std::numeric_limits<double>::infinity();
  int iterations = 0;  // refinement iterations
};

}  // namespace ecompass::calibration
