// Shared pieces of the quaternion filters (QuaternionEkf, QuaternionUkf): process-noise
// parameters, the filter state, and the base class OrientationFilter holding what the two do
// alike (initialisation, propagation without a gyroscope, the rest update of the bias, and the
// application of a gain to the error state).
//
// Both filters estimate the orientation q (body FRD -> magnetic NED) and the gyroscope bias b
// (rad/s, body). The covariance P (6x6) is that of the error state dx = (dtheta, db), where the
// attitude error is a small rotation in the world frame: q_true = exp(dtheta) * q_est (the
// multiplicative / error-state form). In that form dtheta_z is exactly the heading error, which
// makes a heading-only magnetometer update simple: its gain is zeroed on dtheta_x, dtheta_y and
// on the bias components that would tilt, so a magnetic disturbance never moves roll or pitch.
//
// Measurement variances are passed to each update by the caller (AttitudeEstimator derives them
// from noise densities and the disturbance detectors), so the filters hold no policy.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace ecompass::fusion {

struct OrientationFilterParams {
  // Gyroscope rate noise including unmodelled rate errors (scale factor, axis misalignment,
  // sampling jitter), as a density: attitude random walk per sqrt(second). rad/s/sqrt(Hz).
  // Default 0.005 (0.29 deg/s/sqrt(Hz)): well above a MEMS gyro's white noise (~0.01
  // deg/s/sqrt(Hz)) because over a handheld or vehicle motion the scale/misalignment errors
  // dominate.
  double gyro_noise_density = 0.005;
  // Relative rate error (scale factor, axis misalignment, g-sensitivity): adds
  // (gyro_relative_error * |w|)^2 to the squared density while turning, so fast motion makes the
  // filter rely more on the accelerometer and magnetometer. Treated as white over ~1 s. 1.
  // Default 0.002: a calibrated MEMS gyro's scale and misalignment errors are 0.1-0.5 %
  // (BROAD's gyro integrates 150 s of fast rotation to within 1 deg of heading). With the
  // quasi-inertially low-passed accelerometer (inertial_accel_lowpass.hpp) the tilt measurement
  // no longer carries the motion's linear acceleration, so trusting it more while turning helps;
  // with the raw accelerometer it did not (BROAD trial 28 inclination 3.2 -> 10 deg at 0.01).
  double gyro_relative_error = 0.002;
  // Gyroscope bias random walk. rad/s per sqrt(s). Default 1e-4 (bias drifts ~0.3 deg/s an hour).
  double gyro_bias_random_walk = 1e-4;
  // 1-sigma of the initial bias. rad/s. Default 0.0087 (0.5 deg/s).
  double initial_bias_sigma = 0.0087;
  // 1-sigma of the initial roll/pitch and heading (from one accelerometer/magnetometer sample).
  // rad.
  double initial_tilt_sigma = 0.05;    // ~3 deg
  double initial_heading_sigma = 0.2;  // ~11 deg
  // Magnitude limit of the bias estimate. rad/s. Default 0.087 (5 deg/s).
  double max_bias = 0.087;
  // Attitude random walk used when propagating without a gyroscope. rad/s/sqrt(Hz). Default 1.
  double no_gyro_rate_noise_density = 1.0;
};

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

struct OrientationFilterState {
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();  // body -> magnetic NED
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero();              // rad/s, body
  Matrix6d covariance = Matrix6d::Identity();                       // of (dtheta_world, dbias)
  bool initialized = false;
};

// What the newest heading update did: its innovation (rad), innovation variance (rad^2) and the
// gain it applied to the heading (0..1; 0 when no update was made).
struct HeadingUpdateResult {
  double innovation = 0.0;
  double innovation_variance = 0.0;
  double heading_gain = 0.0;
};

// 1-sigma (rad) of heading, pitch and roll from the error covariance. Heading is the world-down
// component; pitch and roll are the components about the horizontal right axis and the body
// forward axis.
struct AttitudeSigma {
  double heading = 0.0;
  double pitch = 0.0;
  double roll = 0.0;
};
AttitudeSigma attitude_sigma(const OrientationFilterState& state);

// Base of QuaternionEkf and QuaternionUkf: they differ only in how they propagate and how they
// linearise the accelerometer and magnetometer measurements.
class OrientationFilter {
 public:
  using Params = OrientationFilterParams;
  using State = OrientationFilterState;

  // Starts from `orientation` with the initial covariance of Params (bias zero unless given).
  void initialize(const Eigen::Quaterniond& orientation,
                  const Eigen::Vector3d& gyro_bias = Eigen::Vector3d::Zero());
  // Grows the attitude uncertainty over dt without a rate measurement (orientation held).
  void predict_without_gyro(double dt);
  // Rest: the low-passed gyro reading measures the bias; `variance` per axis ((rad/s)^2).
  // The measurement is linear (h = b, H = [0, I]), the same update for both filters.
  // bias_only: the gain's attitude part is dropped. The plain KF gain also turns the attitude
  // back by the drift its covariance says the old bias caused; while the filter aligns, the
  // magnetometer and accelerometer have held the attitude (their gains are high then), so that
  // correction counts the drift twice.
  void update_rest(const Eigen::Vector3d& gyro_lowpass, double variance, bool bias_only = false);

  const State& state() const { return state_; }
  void set_state(const State& state) { state_ = state; }
  const Params& params() const { return params_; }
  // Turns the estimate by `angle` (rad) about the world's down axis (a heading correction made
  // beside the filter, e.g. GyroScaleEstimator's); the covariance is kept.
  void rotate_heading(double angle);
  // The newest update_mag_heading's result (for estimators beside the filter).
  const HeadingUpdateResult& last_heading_update() const { return last_heading_update_; }
  void reset() { state_ = State{}; }

 protected:
  explicit OrientationFilter(Params params) : params_(params) {}
  ~OrientationFilter() = default;

  // Applies a 3-D measurement given its cross-covariance pxz = P H^T (or the unscented
  // equivalent), innovation covariance s (noise included) and innovation.
  void apply_update(const Eigen::Matrix<double, 6, 3>& pxz, const Eigen::Matrix3d& s,
                    const Eigen::Vector3d& innovation);
  // Applies a scalar heading measurement (cross-covariance pxz, innovation variance s) with the
  // gain restricted to heading (project_gain_to_heading).
  void apply_heading_update(const Vector6d& pxz, double s, double innovation);
  // q <- exp(dtheta) q, b <- b + db (bias magnitude limited to Params::max_bias).
  void inject(const Vector6d& dx);

  Params params_;
  State state_;
  HeadingUpdateResult last_heading_update_;
};

// Covariance after an update with an arbitrary (here: projected) gain K for a scalar measurement
// with cross-covariance pxz = P H^T and innovation variance s: P - K pxz^T - pxz K^T + K s K^T.
Matrix6d covariance_after_gain(const Matrix6d& p, const Vector6d& gain, const Vector6d& pxz,
                               double s);

// Restricts a heading-update gain to heading: zeroes the world tilt components and keeps only the
// bias component along the body direction of world down (`down_body`), which rotates about the
// vertical only.
void project_gain_to_heading(Vector6d& gain, const Eigen::Vector3d& down_body);

}  // namespace ecompass::fusion
