// The magnetometer calibration file written by `ecompass calibrate` and read by `ecompass fuse
// --calibration` (and any other tool): a small JSON object.
//
//   m_cal = soft_iron * (m_raw - hard_iron_uT),   |m_cal| = field_uT
//
// Keys: hard_iron_uT [3], soft_iron [3][3] (row-major), field_uT, dip_deg (null without
// accelerometer data), fit_error_pct, coverage_pct, heading_uncertainty_deg, model
// ("sphere"|"diag"|"full"), samples, quality ("good"|"poor"), hint, reason.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <limits>
#include <string>

#include "ecompass/calibration/calibration_types.hpp"
#include "ecompass/expected.hpp"

namespace ecompass::calibration {

struct MagCalibrationFile {
  Eigen::Vector3d hard_iron_uT = Eigen::Vector3d::Zero();      // subtracted from the raw reading
  Eigen::Matrix3d soft_iron = Eigen::Matrix3d::Identity();     // applied after the offset
  double field_uT = std::numeric_limits<double>::quiet_NaN();  // |m_cal|
  double dip_deg = std::numeric_limits<double>::quiet_NaN();   // NaN when unknown
  double fit_error_pct = std::numeric_limits<double>::quiet_NaN();
  double coverage_pct = std::numeric_limits<double>::quiet_NaN();
  double heading_uncertainty_deg = std::numeric_limits<double>::quiet_NaN();  // 1 sigma
  std::string model;  // "sphere", "diag" or "full"
  std::size_t samples = 0;
  std::string quality;  // "good" or "poor"
  std::string hint;     // which motion would improve the fit (may be empty)
  std::string reason;   // why this model was chosen

  MagCalibration as_calibration() const { return {hard_iron_uT, soft_iron, field_uT}; }
  // m_cal = soft_iron * (raw - hard_iron_uT).
  Eigen::Vector3d apply(const Eigen::Vector3d& raw_uT) const {
    return soft_iron * (raw_uT - hard_iron_uT);
  }
};

// Serialises `cal` as the JSON text described above (pretty-printed, trailing newline).
std::string calibration_to_json(const MagCalibrationFile& cal);

// Parses JSON text. Requires hard_iron_uT, soft_iron and field_uT, a calibration that
// check_calibration() accepts (a reflection, det <= 0, an asymmetric soft iron, a field of 0 or
// 1e200 are refused); the other keys are optional but checked when present. The error names the
// key; a syntax error names line and column.
Expected<MagCalibrationFile> parse_calibration_json(const std::string& text);

// Reads (at most 1 MiB) and parses a calibration file. The error starts with the path
// ("PATH: missing key 'soft_iron'", "PATH: cannot open: ...").
Expected<MagCalibrationFile> load_calibration_json(const std::string& path);

}  // namespace ecompass::calibration
