// Accelerometer calibration with the magnetometer's machinery: from static readings in many
// orientations, find offset, scale and cross-axis terms so that |a_cal| = g everywhere:
//   a_cal = scale * (a_raw - offset_mps2),   scale symmetric (scale factors + cross-axis).
// Same pipeline as EllipsoidFit: sphere and Li-Griffiths first guesses, Levenberg-Marquardt
// geometric refinement (radius fixed to g instead of fitted), named rejections.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "ecompass/calibration/calibration_types.hpp"

namespace ecompass::calibration {

struct AccelCalibrationResult {
  Rejection rejection = Rejection::kNone;
  Model model = Model::kFull;
  Eigen::Vector3d offset_mps2 = Eigen::Vector3d::Zero();
  Eigen::Matrix3d scale = Eigen::Matrix3d::Identity();
  double fit_error_pct = std::numeric_limits<double>::quiet_NaN();  // RMS(|a_cal| - g) / g
  double coverage_pct = 0.0;  // equal-area bins of the calibrated directions
  double condition_number = std::numeric_limits<double>::quiet_NaN();
  std::string reason;

  bool accepted() const { return rejection == Rejection::kNone; }
  Eigen::Vector3d apply(const Eigen::Vector3d& raw) const { return scale * (raw - offset_mps2); }
};

class AccelCalibration {
 public:
  struct Params {
    Model model = Model::kFull;     // kSphere: offset only (+ common scale); kDiag: + axis scales
    double gravity_mps2 = 9.80665;  // the magnitude every calibrated static reading should have
    std::size_t min_samples = 12;   // static readings needed (from at least 6 orientations)
    double min_planarity = 0.05;    // as EllipsoidFit::Params::min_planarity
    double max_scale_error = 0.3;   // |raw radius / g - 1| above: kFieldOutOfRange
    int max_iterations = 50;
  };

  AccelCalibration() = default;
  explicit AccelCalibration(const Params& params) : params_(params) {}

  // `static_mps2`: readings (or averages of readings) taken at rest in different orientations.
  AccelCalibrationResult fit(const std::vector<Eigen::Vector3d>& static_mps2) const;

 private:
  Params params_;
};

}  // namespace ecompass::calibration
