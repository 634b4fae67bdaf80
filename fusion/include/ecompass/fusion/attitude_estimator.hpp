// AttitudeEstimator: the one entry point that the DDS fusion component and `ecompass fuse` both
// drive, so live and offline give the same numbers for the same input.
//
// Use:
//   AttitudeEstimator est(params);              // params.filter = kKf | kEkf | kUkf
//   est.update_gyro(t_ns, w);                   // rad/s, sensor frame
//   est.update_accel(t_ns, f);                  // m/s^2 specific force, sensor frame
//   est.update_mag(t_ns, m);                    // uT (calibrated), sensor frame
//   AttitudeEstimate e = est.estimate();        // heading/pitch/roll, quaternion, sigma, flags
// Samples may come in any interleaving; timestamps are ns since the epoch, each sensor's
// stream increasing. The state is propagated to each sample's time with the gyroscope (rate held
// between gyro samples, trapezoidal between two of them), then the sample's update is applied.
// Samples at the same time stamp: pass gyro first (as `ecompass fuse` does per CSV row).
// A sample with a NaN component is skipped (predict only) and flagged HEADING_FLAG_SAMPLE_SKIPPED
// until that sensor delivers a valid sample again. A sample older than the state is applied at
// the state's time (counted in out_of_order_samples()).
//
// The filter runs in the magnetic frame. With a declination (configured, or from the World
// Magnetic Model via set_position) the estimate also carries true heading, and `orientation`
// is referenced to true north; without one, true heading is NaN and `orientation` is magnetic.
//
// Detection (shared by all three filters): magnetic disturbance from field strength and dip
// (MagneticDisturbanceDetector), linear acceleration from |f| vs g (detect_linear_acceleration),
// rest with gyro-bias estimation (RestDetector, EKF/UKF). Measurement variances come from noise
// densities (MeasurementNoiseParams): variance = density^2 / interval since the previous update
// of that kind, so the filters behave the same at any sample rate (real magnetometer and
// accelerometer errors are correlated in time and do not average out by sampling faster).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <limits>
#include <optional>
#include <string_view>
#include <vector>

#include "ecompass/fusion/gyro_scale_estimator.hpp"
#include "ecompass/fusion/heading_flags.hpp"
#include "ecompass/fusion/heading_kalman_filter.hpp"
#include "ecompass/fusion/inertial_accel_lowpass.hpp"
#include "ecompass/fusion/linear_acceleration_detector.hpp"
#include "ecompass/fusion/magnetic_disturbance_detector.hpp"
#include "ecompass/fusion/magnetic_heading_gate.hpp"
#include "ecompass/fusion/orientation_filter.hpp"
#include "ecompass/fusion/quaternion_ekf.hpp"
#include "ecompass/fusion/quaternion_ukf.hpp"
#include "ecompass/fusion/rest_detector.hpp"
#include "ecompass/fusion/rotation.hpp"
#include "ecompass/fusion/rts_smoother.hpp"
#include "ecompass/fusion/tilt_compensator.hpp"

namespace ecompass::fusion {

class WorldMagneticModel;

// Same order as the IDL enum ecompass::FilterKind.
enum class FilterKind { kKf = 0, kEkf = 1, kUkf = 2 };
std::string_view to_string(FilterKind kind);  // "kf", "ekf", "ukf"
std::optional<FilterKind> parse_filter_kind(std::string_view text);

// Measurement noise as densities (1-sigma error of a 1 s average).
struct MeasurementNoiseParams {
  // Gravity direction from the accelerometer low-passed in a quasi-inertial frame
  // (inertial_accel_lowpass.hpp; EKF/UKF), per axis. rad*sqrt(s). Default 0.01 (0.6 deg over
  // 1 s): what is left after the low-pass is the slow part of the linear acceleration and the
  // drift of the gyro-carried frame. With the gyro density of 0.005 this gives a tilt time
  // constant of about 0.01 / 0.005 = 2 s on top of the low-pass's 3 s.
  double accel_direction_noise_density = 0.01;
  // Heading from the magnetometer. rad*sqrt(s). Default 0.3 (17 deg over 1 s, 5.4 deg over
  // 10 s): residual calibration error and local field distortion give heading errors of a few
  // degrees that depend on orientation and place and persist for tens of seconds (BROAD's
  // maker-calibrated magnetometer: a mean heading error of 1.1 deg over 3 minutes of rotation),
  // so the heading leans on the gyro for about a minute (time constant ~0.3 / 0.005 = 60 s).
  // EKF/UKF; the KF has its own (HeadingKalmanFilterParams).
  double mag_heading_noise_density = 0.3;
  // Initial alignment (EKF/UKF). Treating that slow error as white noise of the density above
  // is right over minutes but far too pessimistic for the first seconds: there the error to
  // remove is the first sample's (noise, tilt while moving), which a few seconds of magnetometer
  // samples average out, while the slow error is only the few degrees it is at any time. So the
  // density used starts at mag_alignment_noise_density and rises linearly to
  // mag_heading_noise_density over mag_alignment_time_s after initialisation: the heading
  // converges (sigma below 5 deg) in about a second instead of 10 s, and its sigma then
  // stays near the 2-3 deg steady value. rad*sqrt(s), s. Defaults 0.1, 5. An alignment density
  // equal to mag_heading_noise_density (or a time of 0) turns the ramp off.
  double mag_alignment_noise_density = 0.1;
  double mag_alignment_time_s = 5.0;
  // Field weight in fast motion (EKF/UKF): the heading variance is multiplied by
  // 1 + (d |w| / mag_motion_rate_radps)^2, d the distance between the newest accelerometer
  // direction and the filter's gravity (unit vectors), |w| the turn rate. rad/s. Default 0: off.
  double mag_motion_rate_radps = 0.0;
  // Gyro bias measured by the low-passed rate at rest. rad/s*sqrt(s). Default 0.001
  // (0.06 deg/s over 1 s of rest).
  double rest_bias_noise_density = 0.001;
  // Bounds of the update interval used in variance = density^2 / interval. s. 0.001 .. 0.1.
  double min_update_interval_s = 0.001;
  double max_update_interval_s = 0.1;
};

struct AttitudeEstimatorParams {
  FilterKind filter = FilterKind::kEkf;
  // Mounting: rotation from sensor axes to body FRD (v_body = sensor_to_body * v_sensor).
  Eigen::Matrix3d sensor_to_body = Eigen::Matrix3d::Identity();
  // Magnetic declination, east positive. deg. NaN: unknown (true heading NaN).
  double declination_deg = std::numeric_limits<double>::quiet_NaN();
  MeasurementNoiseParams noise;
  OrientationFilterParams orientation;  // EKF and UKF
  HeadingKalmanFilterParams kf;         // KF
  TiltCompensatorParams tilt;           // gimbal threshold
  MagneticDisturbanceParams mag_disturbance;
  MagneticHeadingGateParams mag_heading_gate;  // EKF and UKF
  LinearAccelerationParams linear_acceleration;
  InertialAccelLowpassParams accel_lowpass;  // EKF and UKF: tilt measurement
  RestDetectorParams rest;
  GyroScaleEstimatorParams gyro_scale;  // EKF and UKF
  // No gyro sample within this time: HEADING_FLAG_NO_GYRO and propagation without rate. s. 0.5
  double gyro_timeout_s = 0.5;
  // HEADING_FLAG_INITIALIZING until this long after the first solution and heading sigma below
  // converged_heading_sigma_deg. s, deg. 1.0, 5.0
  double initialization_time_s = 1.0;
  double converged_heading_sigma_deg = 5.0;
  // EKF/UKF: a 1-sigma heading error the covariance does not model, added in quadrature to the
  // reported heading_sigma_deg (not to the filter): the magnetometer's slow, orientation- and
  // place-dependent error (residual calibration, nearby iron) that no time average removes.
  // deg. Default 0: the covariance alone covers the BROAD errors (within 2 sigma on 99-100 % of
  // the scored samples of all eight recordings; fusion/README.md).
  double heading_sigma_floor_deg = 0.0;
};

struct AttitudeEstimate {
  bool valid = false;  // false until accelerometer and magnetometer were seen
  // The filter's state is no longer finite, or its variances are not all positive (a parameter
  // outside the range it can work in, e.g. a gyro noise density of 1e10: the covariance's
  // arithmetic breaks down and the heading sigma would read 0): nothing of this estimate means
  // anything and `valid` is false. A caller fails (offline) or resets the estimator (live).
  bool diverged = false;
  std::int64_t stamp_ns = 0;  // time of the newest sample used
  double magnetic_heading_deg = std::numeric_limits<double>::quiet_NaN();  // [0, 360)
  double true_heading_deg = std::numeric_limits<double>::quiet_NaN();  // NaN without declination
  double declination_deg = std::numeric_limits<double>::quiet_NaN();
  double roll_deg = std::numeric_limits<double>::quiet_NaN();   // [-180, 180]
  double pitch_deg = std::numeric_limits<double>::quiet_NaN();  // [-90, 90]
  // body FRD -> NED; true north when the declination is known, else magnetic north.
  Eigen::Quaterniond orientation =
      Eigen::Quaterniond(std::numeric_limits<double>::quiet_NaN(), 0, 0, 0);
  Eigen::Quaterniond orientation_magnetic = orientation;                // body FRD -> magnetic NED
  double heading_sigma_deg = std::numeric_limits<double>::quiet_NaN();  // 1 sigma, from covariance
  double pitch_sigma_deg = std::numeric_limits<double>::quiet_NaN();
  double roll_sigma_deg = std::numeric_limits<double>::quiet_NaN();
  Eigen::Vector3d gyro_bias_radps = Eigen::Vector3d::Zero();  // body; zero for the KF
  // The gyroscope's estimated scale error per body axis (GyroScaleEstimator; 0.01 = it reads
  // 1 % high). Zero for the KF or with the estimator off.
  Eigen::Vector3d gyro_scale = Eigen::Vector3d::Zero();
  std::uint32_t flags = kFlagInitializing;  // kFlag* (= HEADING_FLAG_*)
  FilterKind filter = FilterKind::kEkf;
};

class AttitudeEstimator {
 public:
  explicit AttitudeEstimator(AttitudeEstimatorParams params = {});

  void update_gyro(std::int64_t t_ns, const Eigen::Vector3d& rate_radps);
  void update_accel(std::int64_t t_ns, const Eigen::Vector3d& specific_force_mps2);
  void update_mag(std::int64_t t_ns, const Eigen::Vector3d& field_uT);

  AttitudeEstimate estimate() const;

  // Declination (deg, east positive; NaN = unknown).
  void set_declination_deg(double declination_deg);
  // Declination and expected dip from the World Magnetic Model at a position (deg, m above the
  // WGS-84 ellipsoid) and decimal year. Returns the declination (deg).
  double set_position(const WorldMagneticModel& model, double latitude_deg, double longitude_deg,
                      double height_m, double decimal_year);
  // Expected field strength (uT, as the calibrated magnetometer reports it) and dip (deg),
  // e.g. from the calibration; NaN parts are learned from the first samples.
  void set_magnetic_reference(double field_uT, double dip_deg);
  // Whether the magnetometer input is calibrated (HEADING_FLAG_UNCALIBRATED when not). Default
  // true.
  void set_mag_calibrated(bool calibrated) { mag_calibrated_ = calibrated; }

  // Offline smoothing (KF only; `ecompass fuse --smooth`). While on, every KF prediction is
  // recorded in a HeadingRtsSmoother (about 0.17 kB per prediction; `expected_predictions`
  // reserves the memory at once, e.g. the number of rows of a file). Returns false, and records
  // nothing, for the EKF/UKF, which have no smoother. Off by default: the live component and the
  // default `fuse` are causal. reset() empties the recording (recording stays on).
  bool record_for_smoothing(bool on, std::size_t expected_predictions = 0);
  // The epoch of the current estimate() in the recorded history (HeadingRtsSmoother's index).
  std::size_t smoothing_epoch() const { return kf_history_.predictions(); }
  // Backward pass over what was recorded: the smoothed KF state of every epoch (index =
  // smoothing_epoch() of the estimate). Hands the recording over (smoothing_epoch() restarts at 0).
  std::vector<HeadingKalmanFilter::State> take_smoothed_kf_states();
  // `forward` (an estimate() taken at some epoch) with its attitude taken from `smoothed`, the
  // smoothed KF state of that epoch: angles, quaternion and sigmas from the smoothed state and
  // covariance, HEADING_FLAG_INITIALIZING from the smoothed heading sigma alone (the smoothed
  // estimate near the start uses the later samples, so the forward pass's settling time does not
  // apply) and HEADING_FLAG_GIMBAL from the smoothed pitch. The detector flags (disturbances,
  // rest, skipped samples) stay those of the forward pass. An invalid `forward` is returned as is.
  AttitudeEstimate smoothed_estimate(const AttitudeEstimate& forward,
                                     const HeadingKalmanFilter::State& smoothed) const;
  // The two steps at once, in place: each of `estimates` (estimates[i] taken at epoch
  // epochs[i], the smoothing_epoch() at the time) is replaced by its smoothed counterpart.
  // Hands the recording over. Estimates without a smoothed state (invalid ones, or epochs past
  // the recording) stay as they are.
  void smooth_estimates(std::vector<AttitudeEstimate>& estimates,
                        const std::vector<std::size_t>& epochs);

  const AttitudeEstimatorParams& params() const { return params_; }
  std::uint64_t out_of_order_samples() const { return out_of_order_; }
  std::uint64_t skipped_samples() const { return skipped_; }
  // Back to the state after construction (declination and magnetic reference kept).
  void reset();

 private:
  enum Sensor : std::uint32_t { kGyro = 1, kAccel = 2, kMag = 4 };
  bool uses_quaternion_filter() const { return params_.filter != FilterKind::kKf; }
  bool gyro_fresh(std::int64_t t_ns) const;
  // Propagates the filter state to t_ns with the held gyro rate (no-op if t_ns <= state time).
  void propagate_to(std::int64_t t_ns);
  void propagate(double dt, const Eigen::Vector3d* rate);
  void try_initialize(std::int64_t t_ns);
  // EKF/UKF magnetometer heading density at t_ns: the alignment ramp, then the steady density.
  double mag_heading_density(std::int64_t t_ns) const;
  Eigen::Quaterniond magnetic_orientation() const;
  // The filter's state is finite and its variances positive (see AttitudeEstimate::diverged).
  bool state_is_sound() const;
  const OrientationFilterState& orientation_state() const;
  // EKF/UKF tilt update from the quasi-inertially low-passed specific force, gated.
  void update_orientation_tilt(std::int64_t t_ns, const Eigen::Vector3d& f, double dt_accel);
  Eigen::Vector3d down_in_body() const;
  // EKF/UKF: whether MagneticHeadingGate rejects the field `m` (body) as changed direction.
  bool mag_heading_rejected(const Eigen::Vector3d& m, double dt_mag, const Eigen::Vector3d& rate);
  double interval(std::int64_t& last_ns, std::int64_t t_ns) const;
  // Fills the attitude of `e` (magnetic angles in rad, their 1-sigma), the true-north fields when
  // the declination is known, and HEADING_FLAG_GIMBAL.
  void set_attitude(AttitudeEstimate& e, const Eigen::Quaterniond& q_magnetic,
                    const EulerAngles& angles, const AttitudeSigma& sigma) const;
  void set_kf_attitude(AttitudeEstimate& e, const HeadingKalmanFilter::State& state) const;
  void skip(Sensor sensor, std::int64_t t_ns);

  AttitudeEstimatorParams params_;
  TiltCompensator tilt_;
  QuaternionEkf ekf_;
  QuaternionUkf ukf_;
  HeadingKalmanFilter kf_;
  HeadingRtsSmoother kf_history_;
  MagneticDisturbanceDetector mag_detector_;
  MagneticHeadingGate mag_heading_gate_;
  InertialAccelLowpass accel_lowpass_;
  // One gate per body axis, on that component of the tilt measurement's deviation.
  std::array<LinearAccelerationGate, 3> accel_gates_;
  RestDetector rest_;
  GyroScaleEstimator gyro_scale_;
  double declination_rad_ = std::numeric_limits<double>::quiet_NaN();
  bool mag_calibrated_ = true;
  double reference_field_ = std::numeric_limits<double>::quiet_NaN();
  double reference_dip_rad_ = std::numeric_limits<double>::quiet_NaN();

  // Run-time state.
  bool initialized_ = false;
  bool have_state_time_ = false;
  std::int64_t state_ns_ = 0;
  std::int64_t init_ns_ = 0;
  bool have_gyro_ = false, have_accel_ = false, have_mag_ = false;
  std::int64_t gyro_ns_ = 0, accel_ns_ = 0, mag_ns_ = 0;  // newest valid sample of each sensor
  Eigen::Vector3d gyro_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_ = Eigen::Vector3d::Zero(), mag_ = Eigen::Vector3d::Zero();
  // Time of the previous update of each kind (0: none yet), for variance = density^2 / interval.
  std::int64_t accel_update_ns_ = 0, mag_update_ns_ = 0, rest_update_ns_ = 0;
  bool accel_disturbed_ = false, mag_disturbed_ = false;
  bool accel_rejecting_ = false;  // the gate rejected the previous tilt update: hold its reference
  std::uint32_t skipped_mask_ = 0;
  std::uint64_t out_of_order_ = 0, skipped_ = 0;
  bool record_kf_ = false;
  TiltSolution last_tilt_;
};

}  // namespace ecompass::fusion
