// Magnetometer calibration from a batch of readings: hard iron, soft iron and field strength,
// optionally aided by the accelerometer, with quality metrics and an honest uncertainty.
//
// Pipeline (EllipsoidFit::fit, one function per stage in ellipsoid_fit.cpp):
//  1. select_samples: finite readings; gravity directions from static accelerometer readings;
//  2. degenerate_reason: not constant, not coplanar;
//  3. make_first_guesses: linear sphere fit; ellipsoid-specific algebraic fit (Li & Griffiths
//     2004); with accelerometer data, a linear fit of the hard iron from "the vertical field
//     component is constant" (m.d = b.d + B sin(dip)); estimate_noise from the most flexible fit;
//  4. fit_candidates: Levenberg-Marquardt geometric refinement of every model (sphere, diag,
//     full), maximum likelihood of field magnitude plus, where gravity is known, the dip
//     constraint; choose_model: the forced one, or (auto) the lowest BIC = chi2 + P ln(rows)
//     among well-conditioned positive-definite fits; check_model: the same model-error check for
//     both (chi2/dof against the most flexible fit's noise, and a forced model the BIC refutes);
//  5. bootstrap_correct: parametric bootstrap bias correction and replicate spread; parameter
//     covariance (inverse information, scaled up by chi2/dof when the scatter exceeds the noise
//     model and by the residuals' correlation time in reading order) -> predicted 1-sigma heading
//     error over orientations up to 45 deg tilt (+ a refuted forced model's heading error);
//     fill_calibration: the figures of the calibration written;
//  6. judge: rejection (named reason; poor coverage first) or quality good/poor, with a hint of
//     which motion would help most.
// Readings are expected in time order (the correlation time is measured along it).
// Output: m_cal = soft_iron * (m_raw - hard_iron_uT) with soft_iron = B * W, W mapping the
// ellipsoid onto the unit sphere; B is chosen so that det(soft_iron) = 1 (B = the geometric mean
// of the semi-axes), so |m_cal| = B and the calibrated sphere keeps the raw ellipsoid's volume.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "ecompass/calibration/calibration_types.hpp"

namespace ecompass::calibration {

struct FitResult {
  Rejection rejection = Rejection::kNone;
  Quality quality = Quality::kRejected;
  Model model = Model::kAuto;  // the model used (never kAuto once fitted)
  MagCalibration calibration;
  FitMetrics metrics;
  std::string reason;  // why this model (or why rejected)
  std::string hint;    // which motion would improve a poor fit (empty when good)

  bool accepted() const { return rejection == Rejection::kNone; }
};

class EllipsoidFit {
 public:
  // Every threshold of the fit (meaning, unit, default).
  struct Params {
    // Model fitted: kAuto chooses by BIC among sphere, diag and full; any other is forced.
    // Default kAuto.
    Model model = Model::kAuto;
    // Fewer finite readings are rejected (kTooFewSamples); never fewer than 10. Default 30.
    std::size_t min_samples = 30;
    // Fitted field strength outside [min, max] is rejected (kFieldOutOfRange), uT. Default
    // 10-100 (the geomagnetic field is 25-65 uT).
    double min_field_uT = 10.0;
    double max_field_uT = 100.0;
    // Calibrated directions covering less of the sphere (equal-area bins, coverage.hpp) are
    // rejected (kPoorCoverage), percent. Default 8.
    double min_coverage_pct = 8.0;
    // Readings whose largest principal standard deviation is below this are constant
    // (kDegenerate), uT. Default 0.05 (a sensor's noise).
    double min_spread_uT = 0.05;
    // RMS angle of the gravity directions from their mean below which the motion was flat
    // (yaw only): a fit whose calibrated directions then cover too little of the sphere is
    // rejected for coverage even if its field is out of range too, deg. Default 10.
    double min_tilt_spread_deg = 10.0;
    // Smallest / largest principal standard deviation below which the readings count as
    // coplanar (kDegenerate), ratio. Default 0.05.
    double min_planarity = 0.05;
    // The same ratio below which the motion counts as flat whatever the accelerometer says (a
    // vehicle's braking and cornering tilt the specific force by up to 30 deg while the sensor
    // only turns about one axis): a fit whose coverage is poor is then rejected for coverage,
    // not for its field, ratio. Default 0.15 (a yaw-only drive with a ramp: 0.02-0.07; BROAD's
    // hand-held recordings, tilting: 0.22-0.73).
    double flat_planarity = 0.15;
    // Predicted 1-sigma heading error above which the fit is poor, deg. Default 1.
    double heading_uncertainty_limit_deg = 1.0;
    // RMS(|m_cal| - B) / B above which the fit is poor (disturbed or wrong model), percent.
    // Default 5.
    double max_fit_error_pct = 5.0;
    // Auto model choice skips models whose scaled information matrix is worse conditioned,
    // ratio. Default 1e9.
    double max_condition_number = 1e9;
    // chi2 / dof of the chosen model (noise from the most flexible fit) above which the model
    // itself is wrong (e.g. a forced sphere on soft-iron data) and the fit poor, ratio.
    // Default 4.
    double max_chi2_ratio = 4.0;
    // A forced model simpler than the one the data choose (lowest BIC) whose BIC exceeds that
    // one's by more than this is refuted by the data: poor, and the heading difference between
    // the two is added to its uncertainty. Default 10 ("very strong" evidence, R. E. Kass and
    // A. E. Raftery, "Bayes factors", JASA 90, 1995).
    double max_bic_excess = 10.0;
    // Use accelerometer readings for the dip constraint. Default true.
    bool use_accel = true;
    // Accelerometer readings needed (finite, static) before they are used, count. Default 10.
    std::size_t min_accel_samples = 10;
    // Accelerometer readings whose magnitude differs from the median by more than this are not
    // used (the sensor was accelerating), m/s^2. Default 0.5.
    double accel_static_tolerance_mps2 = 0.5;
    // Accelerometer noise per axis, 1 sigma, m/s^2: a floor, the fit raises it when the data
    // scatter more. Default 0.02.
    double accel_noise_mps2 = 0.02;
    // Gravity, only for converting the accelerometer noise to an angle, m/s^2. Default 9.80665.
    double gravity_mps2 = 9.80665;
    // Reading noise relative to the field assumed for the first refinement, before it is
    // estimated from the most flexible fit, fraction. Default 0.01.
    double initial_noise_fraction = 0.01;
    // Dip assumed for the heading-uncertainty prediction when no accelerometer data is given,
    // deg. Default 65 (typical of Europe and North America; higher dips give larger errors).
    double assumed_dip_deg = 65.0;
    // Levenberg-Marquardt iterations per candidate and first guess, count. Default 50.
    int max_iterations = 50;
    // Parametric-bootstrap replicates for bias correction and the uncertainty, count (0: off;
    // the linearised covariance alone then underestimates band-limited, noisy cases). Default 4.
    int bootstrap_replicates = 4;
    // Iterations of the bootstrap bias correction, count. Default 2.
    int bootstrap_rounds = 2;
  };

  EllipsoidFit() = default;
  explicit EllipsoidFit(const Params& params) : params_(params) {}
  const Params& params() const { return params_; }

  // `accel_mps2` is empty or has one entry per reading (NaN entries: none for that reading).
  FitResult fit(const std::vector<Eigen::Vector3d>& mag_uT,
                const std::vector<Eigen::Vector3d>& accel_mps2 = {}) const;

 private:
  Params params_;
};

// Heading (deg, clockwise from magnetic north, [0, 360)) of a calibrated body-FRD field for a
// known roll and pitch (rad): the tilt compensation of the method.
double tilt_compensated_heading_deg(const Eigen::Vector3d& field_body, double roll_rad,
                                    double pitch_rad);

}  // namespace ecompass::calibration
