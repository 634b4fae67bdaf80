// Magnetometer calibration from a batch of readings: hard iron, soft iron and field strength,
// optionally aided by the accelerometer, with quality metrics and an honest uncertainty.
//
// Pipeline (EllipsoidFit::fit):
//  1. checks: enough finite samples, not constant, not coplanar;
//  2. first guesses: linear sphere fit; ellipsoid-specific algebraic fit (Li & Griffiths 2004);
//     with accelerometer data, a linear fit of the hard iron from "the vertical field component
//     is constant" (m.d = b.d + B sin(dip));
//  3. Levenberg-Marquardt geometric refinement of each candidate model (sphere, diag, full),
//     maximum likelihood of field magnitude plus, where gravity is known, the dip constraint;
//  4. model choice (auto): the lowest BIC = chi2 + P ln(rows) among well-conditioned
//     positive-definite fits; the reason names the figures;
//  5. parametric bootstrap: bias correction and replicate spread (see ellipsoid_fit.cpp);
//     parameter covariance (inverse information, scaled up by chi2/dof when the scatter exceeds
//     the noise model) -> predicted 1-sigma heading error over orientations up to 45 deg tilt;
//  6. rejection (named reason) or quality good/poor, with a hint of which motion would help most
//     (the candidate motion whose extra samples would shrink the predicted error most).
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
  struct Params {
    Model model = Model::kAuto;        // forced model, or kAuto
    std::size_t min_samples = 30;      // fewer finite samples: kTooFewSamples
    double min_field_uT = 10.0;        // fitted field below: kFieldOutOfRange
    double max_field_uT = 100.0;       // fitted field above: kFieldOutOfRange
    double min_coverage_pct = 8.0;     // calibrated directions cover less: kPoorCoverage
    // Smallest / largest standard deviation of the readings along their principal axes below
    // which they count as coplanar (kDegenerate).
    double min_planarity = 0.05;
    double heading_uncertainty_limit_deg = 1.0;  // predicted 1-sigma heading error above: poor
    double max_fit_error_pct = 5.0;    // fit error above: poor (disturbed or wrong model)
    double max_condition_number = 1e9; // auto model choice skips worse-conditioned models
    // chi2 / dof of the chosen model (noise from the most flexible fit) above this: poor, the
    // model itself is wrong (e.g. a forced sphere on soft-iron data).
    double max_chi2_ratio = 4.0;
    bool use_accel = true;             // use accelerometer readings for the dip constraint
    // Accelerometer readings whose magnitude differs from the median by more than this are not
    // used (the sensor was accelerating), m/s^2.
    double accel_static_tolerance_mps2 = 0.5;
    double accel_noise_mps2 = 0.02;    // accelerometer noise per axis, 1 sigma (a floor: the
                                       // fit raises it when the data scatter more)
    double gravity_mps2 = 9.80665;     // only for converting accel noise to an angle
    // Dip assumed for the heading-uncertainty prediction when no accelerometer data is given
    // (deg; 65 is typical of Europe and North America, higher dips give larger errors).
    double assumed_dip_deg = 65.0;
    int max_iterations = 50;           // Levenberg-Marquardt iterations per candidate
    // Parametric-bootstrap replicates for bias correction and the uncertainty (0: off; the
    // linearised covariance alone then underestimates band-limited, noisy cases).
    int bootstrap_replicates = 4;
    int bootstrap_rounds = 2;          // iterations of the bias correction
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
double tilt_compensated_heading_deg(const Eigen::Vector3d& field_body, double roll_rad, double pitch_rad);

}  // namespace ecompass::calibration
