// Plausibility of a magnetometer calibration that comes from outside the fit (a calibration
// file, a saved state, a received sample): what a heading can safely be computed with.
//
// A calibration m_cal = soft_iron * (m_raw - hard_iron_uT) is refused when it would give a silently
// wrong heading: a soft iron with det <= 0 is a reflection (or a collapse) and mirrors the heading
// (358 deg where 180 is right); an asymmetric one is a rotation the fit never produces; huge or
// non-finite numbers overflow downstream.
#pragma once

#include <string>

#include "ecompass/calibration/calibration_types.hpp"

namespace ecompass::calibration {

struct CalibrationLimits {
  // Field strength |m_cal|, uT. Default 1-1000: wider than any geomagnetic field (25-65 uT) and
  // than EllipsoidFit's default acceptance (10-100 uT) so that a fit made with widened limits
  // still loads; 0, negative, 1e200 and non-finite are refused.
  double min_field_uT = 1.0;
  double max_field_uT = 1000.0;
  // Largest hard-iron offset per axis, uT. Default 1e4 (10 mT): beyond the measuring range of
  // any MEMS magnetometer (the widest, AK09916, reads +-4900 uT).
  double max_hard_iron_uT = 1e4;
  // Eigenvalues of the soft iron must lie in [min, max]. Default 0.01-100: the fit writes
  // det = 1 (eigenvalues near 1), other tools may scale it; a collapse or 1e308 is refused.
  double min_soft_iron_eigenvalue = 0.01;
  double max_soft_iron_eigenvalue = 100.0;
  // Largest ratio of the soft iron's eigenvalues (axis stretch). Default 10: ferrous distortion
  // of a mounted sensor stretches axes by tens of percent, the fit's first guess admits 2.
  double max_soft_iron_condition = 10.0;
  // Largest |S - S^T| element relative to the largest |S| element. Default 1e-6: the model is a
  // symmetric matrix (a written file rounds to 17 significant digits, far below this).
  double symmetry_tolerance = 1e-6;
};

// Empty when `cal` is usable; otherwise a one-line reason naming the value, using the calibration
// file's key names ("soft_iron has determinant -1: a reflection, it would mirror the heading").
std::string check_calibration(const MagCalibration& cal, const CalibrationLimits& limits = {});

}  // namespace ecompass::calibration
