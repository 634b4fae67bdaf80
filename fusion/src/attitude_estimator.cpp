#include "ecompass/fusion/attitude_estimator.hpp"

#include <algorithm>
#include <cmath>

#include "ecompass/fusion/lowpass.hpp"
#include "ecompass/fusion/rotation.hpp"
#include "ecompass/fusion/world_magnetic_model.hpp"

namespace ecompass::fusion {

namespace {
constexpr double kNsToS = 1e-9;
}  // namespace

std::string_view to_string(FilterKind kind) {
  switch (kind) {
    case FilterKind::kKf:
      return "kf";
    case FilterKind::kEkf:
      return "ekf";
    case FilterKind::kUkf:
      return "ukf";
  }
  return "?";
}

std::optional<FilterKind> parse_filter_kind(std::string_view text) {
  if (text == "kf") return FilterKind::kKf;
  if (text == "ekf") return FilterKind::kEkf;
  if (text == "ukf") return FilterKind::kUkf;
  return std::nullopt;
}

AttitudeEstimator::AttitudeEstimator(AttitudeEstimatorParams params)
    : params_(params),
      tilt_(params.tilt),
      ekf_(params.orientation),
      ukf_(params.orientation),
      kf_(params.kf),
      kf_history_(params.kf),
      mag_detector_(params.mag_disturbance),
      mag_heading_gate_(params.mag_heading_gate),
      accel_lowpass_(params.accel_lowpass),
      accel_gates_{LinearAccelerationGate(params.linear_acceleration),
                   LinearAccelerationGate(params.linear_acceleration),
                   LinearAccelerationGate(params.linear_acceleration)},
      rest_(params.rest),
      gyro_scale_(params.gyro_scale),
      declination_rad_(params.declination_deg * kDegToRad) {}

void AttitudeEstimator::reset() {
  AttitudeEstimator fresh(params_);
  fresh.declination_rad_ = declination_rad_;
  fresh.mag_calibrated_ = mag_calibrated_;
  fresh.record_kf_ = record_kf_;
  fresh.set_magnetic_reference(reference_field_, reference_dip_rad_ * kRadToDeg);
  *this = fresh;
}

void AttitudeEstimator::set_declination_deg(double declination_deg) {
  declination_rad_ = declination_deg * kDegToRad;
}

double AttitudeEstimator::set_position(const WorldMagneticModel& model, double latitude_deg,
                                       double longitude_deg, double height_m, double decimal_year) {
  const GeomagneticField f = model.field(decimal_year, latitude_deg, longitude_deg, height_m);
  set_declination_deg(f.declination_deg);
  set_magnetic_reference(reference_field_, f.inclination_deg);
  return f.declination_deg;
}

void AttitudeEstimator::set_magnetic_reference(double field_uT, double dip_deg) {
  reference_field_ = field_uT;
  reference_dip_rad_ = dip_deg * kDegToRad;
  mag_detector_.set_reference(reference_field_, reference_dip_rad_);
}

bool AttitudeEstimator::gyro_fresh(std::int64_t t_ns) const {
  return have_gyro_ && static_cast<double>(t_ns - gyro_ns_) * kNsToS <= params_.gyro_timeout_s;
}

double AttitudeEstimator::interval(std::int64_t& last_ns, std::int64_t t_ns) const {
  const MeasurementNoiseParams& n = params_.noise;
  const double dt =
      last_ns == 0 ? n.min_update_interval_s : static_cast<double>(t_ns - last_ns) * kNsToS;
  last_ns = t_ns;
  return std::clamp(dt, n.min_update_interval_s, n.max_update_interval_s);
}

double AttitudeEstimator::mag_heading_density(std::int64_t t_ns) const {
  const MeasurementNoiseParams& n = params_.noise;
  const double since_init = static_cast<double>(t_ns - init_ns_) * kNsToS;
  if (!(since_init < n.mag_alignment_time_s)) return n.mag_heading_noise_density;
  const double ramp = std::max(0.0, since_init) / n.mag_alignment_time_s;
  return n.mag_alignment_noise_density +
         (n.mag_heading_noise_density - n.mag_alignment_noise_density) * ramp;
}

void AttitudeEstimator::propagate(double dt, const Eigen::Vector3d* measured_rate) {
  Eigen::Vector3d scaled;
  const Eigen::Vector3d* rate = measured_rate;
  if (uses_quaternion_filter()) {
    // The low-pass frame follows the bias-corrected gyroscope; without one it cannot, so the
    // average restarts once the gyroscope is back.
    if (rate != nullptr) {
      const Eigen::Vector3d bias = orientation_state().gyro_bias;
      const Eigen::Vector3d corrected = gyro_scale_.correct(*rate - bias);
      if (gyro_scale_.enabled()) {
        gyro_scale_.propagate(corrected, down_in_body(), dt);
        scaled = corrected + bias;  // the filters subtract their bias themselves
        rate = &scaled;
      }
      accel_lowpass_.rotate(corrected, dt);
    } else {
      accel_lowpass_.reset();
    }
  }
  switch (params_.filter) {
    case FilterKind::kEkf:
      if (rate != nullptr)
        ekf_.predict(*rate, dt);
      else
        ekf_.predict_without_gyro(dt);
      break;
    case FilterKind::kUkf:
      if (rate != nullptr)
        ukf_.predict(*rate, dt);
      else
        ukf_.predict_without_gyro(dt);
      break;
    case FilterKind::kKf:
      if (record_kf_) kf_history_.add_prediction(kf_.state(), dt);
      kf_.predict(dt);
      break;
  }
}

bool AttitudeEstimator::record_for_smoothing(bool on, std::size_t expected_predictions) {
  if (uses_quaternion_filter()) return false;
  record_kf_ = on;
  if (on) kf_history_.reserve(expected_predictions);
  return true;
}

std::vector<HeadingKalmanFilter::State> AttitudeEstimator::take_smoothed_kf_states() {
  return kf_history_.take_smoothed(kf_.state());
}

void AttitudeEstimator::smooth_estimates(std::vector<AttitudeEstimate>& estimates,
                                         const std::vector<std::size_t>& epochs) {
  const std::vector<HeadingKalmanFilter::State> states = take_smoothed_kf_states();
  for (std::size_t i = 0; i < estimates.size() && i < epochs.size(); ++i)
    if (epochs[i] < states.size())
      estimates[i] = smoothed_estimate(estimates[i], states[epochs[i]]);
}

void AttitudeEstimator::propagate_to(std::int64_t t_ns) {
  if (!initialized_) {
    if (!have_state_time_ || t_ns > state_ns_) state_ns_ = t_ns;
    have_state_time_ = true;
    return;
  }
  if (t_ns <= state_ns_) {
    if (t_ns < state_ns_) ++out_of_order_;
    return;
  }
  const double dt = static_cast<double>(t_ns - state_ns_) * kNsToS;
  propagate(dt, gyro_fresh(t_ns) ? &gyro_ : nullptr);
  state_ns_ = t_ns;
}

void AttitudeEstimator::skip(Sensor sensor, std::int64_t t_ns) {
  ++skipped_;
  skipped_mask_ |= sensor;
  propagate_to(t_ns);  // predict only
}

void AttitudeEstimator::try_initialize(std::int64_t t_ns) {
  if (initialized_ || !have_accel_ || !have_mag_) return;
  const TiltSolution s = tilt_.solve(accel_, mag_);
  if (!s.valid) return;
  const Eigen::Quaterniond q = quaternion_from_euler(s.roll, s.pitch, s.heading);
  ekf_.initialize(q);
  ukf_.initialize(q);
  kf_.initialize(s.heading, s.pitch, s.roll);
  last_tilt_ = s;
  initialized_ = true;
  init_ns_ = t_ns;
  state_ns_ = std::max(state_ns_, t_ns);
  have_state_time_ = true;
}

const OrientationFilterState& AttitudeEstimator::orientation_state() const {
  return params_.filter == FilterKind::kUkf ? ukf_.state() : ekf_.state();
}

Eigen::Quaterniond AttitudeEstimator::magnetic_orientation() const {
  switch (params_.filter) {
    case FilterKind::kEkf:
      return ekf_.state().orientation;
    case FilterKind::kUkf:
      return ukf_.state().orientation;
    case FilterKind::kKf:
      break;
  }
  return kf_.orientation();
}

Eigen::Vector3d AttitudeEstimator::down_in_body() const {
  return magnetic_orientation().conjugate() * Eigen::Vector3d::UnitZ();
}

void AttitudeEstimator::update_gyro(std::int64_t t_ns, const Eigen::Vector3d& rate_sensor) {
  if (!rate_sensor.allFinite()) {
    skip(kGyro, t_ns);
    return;
  }
  skipped_mask_ &= ~static_cast<std::uint32_t>(kGyro);
  const Eigen::Vector3d w = params_.sensor_to_body * rate_sensor;
  const double dt_gyro = have_gyro_ ? static_cast<double>(t_ns - gyro_ns_) * kNsToS : 0.0;
  if (initialized_ && t_ns > state_ns_) {
    // Trapezoidal rate between two gyro samples, the new rate alone after a pause.
    const Eigen::Vector3d rate = gyro_fresh(t_ns) ? Eigen::Vector3d(0.5 * (gyro_ + w)) : w;
    propagate(static_cast<double>(t_ns - state_ns_) * kNsToS, &rate);
    state_ns_ = t_ns;
  } else {
    propagate_to(t_ns);
  }
  if (dt_gyro >= 0.0) rest_.update_gyro(w, dt_gyro);
  have_gyro_ = true;
  gyro_ = w;
  gyro_ns_ = std::max(gyro_ns_, t_ns);
  if (initialized_ && uses_quaternion_filter() && rest_.at_rest()) {
    const double dens = params_.noise.rest_bias_noise_density;
    const double variance = dens * dens / interval(rest_update_ns_, t_ns);
    // While aligning, the field and gravity have held the attitude: the bias alone is corrected
    // (OrientationFilter::update_rest). BROAD excerpts with 0.5 deg/s more or less gyro bias per
    // axis (their first rest is 5-13 s long), 24 runs: heading RMSE at most 2.67 -> 2.08 deg,
    // mean 1.11 -> 1.05; the full trials as before (06 3.52 -> 3.50); vehicle 0.98 -> 0.96.
    const double since_init = static_cast<double>(t_ns - init_ns_) * kNsToS;
    const bool aligning = since_init < params_.noise.mag_alignment_time_s;
    if (params_.filter == FilterKind::kEkf)
      ekf_.update_rest(rest_.gyro_lowpass(), variance, aligning);
    else
      ukf_.update_rest(rest_.gyro_lowpass(), variance, aligning);
  }
}

void AttitudeEstimator::update_accel(std::int64_t t_ns, const Eigen::Vector3d& f_sensor) {
  if (!f_sensor.allFinite() || f_sensor.squaredNorm() == 0.0) {
    skip(kAccel, t_ns);
    return;
  }
  skipped_mask_ &= ~static_cast<std::uint32_t>(kAccel);
  const Eigen::Vector3d f = params_.sensor_to_body * f_sensor;
  propagate_to(t_ns);
  const double dt_accel = have_accel_ ? static_cast<double>(t_ns - accel_ns_) * kNsToS : 0.0;
  if (dt_accel >= 0.0) rest_.update_accel(f, dt_accel);
  have_accel_ = true;
  accel_ = f;
  accel_ns_ = std::max(accel_ns_, t_ns);
  if (!initialized_) {
    accel_disturbed_ = detect_linear_acceleration(f, params_.linear_acceleration).disturbed;
    try_initialize(t_ns);
    accel_update_ns_ = t_ns;
    return;
  }
  if (uses_quaternion_filter()) {
    update_orientation_tilt(t_ns, f, dt_accel);
    return;
  }
  const LinearAccelerationResult lin = detect_linear_acceleration(f, params_.linear_acceleration);
  accel_disturbed_ = lin.disturbed;
  const double variance = params_.kf.tilt_noise_density * params_.kf.tilt_noise_density /
                              interval(accel_update_ns_, t_ns) +
                          lin.added_variance;
  const TiltSolution s = tilt_.solve_tilt(f, kf_.roll());
  if (!s.valid) return;
  last_tilt_ = s;
  kf_.update(HeadingKalmanFilter::kPitch, s.pitch, variance);
  // In the gimbal zone roll is not observable (held by the tilt solution): no roll update.
  // Elsewhere roll and heading are not de-weighted with 1/cos^2(pitch): at high pitch only
  // their combination is determined, and holding both back against a swinging measurement
  // made the combination wrong (BROAD trial 02: 5.7 -> 5.4 deg heading RMSE without it).
  if (!s.gimbal) kf_.update(HeadingKalmanFilter::kRoll, s.roll, variance);
}

void AttitudeEstimator::update_orientation_tilt(std::int64_t t_ns, const Eigen::Vector3d& f,
                                                double dt_accel) {
  const Eigen::Vector3d f_lowpass = accel_lowpass_.update(f, dt_accel, accel_rejecting_);
  const double dens = params_.noise.accel_direction_noise_density;
  Eigen::Vector3d variance =
      Eigen::Vector3d::Constant(dens * dens / interval(accel_update_ns_, t_ns));
  // The fast average's deviation from the gravity reference, per body axis: braking and
  // accelerating move the measured direction along the body's forward axis only (spoiling
  // pitch), cornering along its lateral axis only (roll). Each component has its own gate, so a
  // manoeuvre rejects just the component it spoils and the filter keeps correcting the other.
  const Eigen::Vector3d reference =
      accel_lowpass_.state().body_to_inertial.conjugate() * accel_lowpass_.reference_inertial();
  const double norms = f_lowpass.norm() * reference.norm();
  const Eigen::Vector3d deviation =
      norms > 0.0 && std::isfinite(norms)
          ? Eigen::Vector3d(f_lowpass.normalized() - reference.normalized())
          : Eigen::Vector3d::Constant(kPi);
  const double residual = accel_lowpass_.residual_bound();
  bool any_reject = false, all_reject = true;
  accel_disturbed_ = false;
  for (int axis = 0; axis < 3; ++axis) {
    const LinearAccelerationGateResult g =
        accel_gates_[axis].update(std::abs(deviation[axis]), residual, dt_accel);
    accel_disturbed_ = accel_disturbed_ || g.disturbed;
    any_reject = any_reject || g.reject;
    all_reject = all_reject && g.reject;
    // A rejected component tells the filter nothing (its gain is ~1e-10).
    if (g.reject) variance[axis] = 1e6;
  }
  accel_rejecting_ = any_reject;  // holds the reference
  if (all_reject) return;
  const Eigen::Matrix3d covariance = variance.asDiagonal();
  if (params_.filter == FilterKind::kEkf)
    ekf_.update_accel(f_lowpass, covariance);
  else
    ukf_.update_accel(f_lowpass, covariance);
}

void AttitudeEstimator::update_mag(std::int64_t t_ns, const Eigen::Vector3d& m_sensor) {
  if (!m_sensor.allFinite() || m_sensor.squaredNorm() == 0.0) {
    skip(kMag, t_ns);
    return;
  }
  skipped_mask_ &= ~static_cast<std::uint32_t>(kMag);
  const Eigen::Vector3d m = params_.sensor_to_body * m_sensor;
  propagate_to(t_ns);
  const double dt_mag =
      have_mag_ ? std::max(0.0, static_cast<double>(t_ns - mag_ns_) * kNsToS) : 0.0;
  have_mag_ = true;
  mag_ = m;
  mag_ns_ = std::max(mag_ns_, t_ns);
  if (!initialized_) {
    try_initialize(t_ns);
    mag_update_ns_ = t_ns;
    if (!initialized_) return;
  }
  Eigen::Vector3d rate = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  if (uses_quaternion_filter() && gyro_fresh(t_ns)) rate = gyro_ - orientation_state().gyro_bias;
  const MagneticDisturbanceResult md = mag_detector_.update(m, down_in_body(), dt_mag, rate.norm());
  mag_disturbed_ = md.disturbed;
  if (uses_quaternion_filter()) {
    if (md.reject) {
      mag_heading_gate_.hold(rate, dt_mag);
    } else if (mag_heading_rejected(m, dt_mag, rate)) {
      mag_disturbed_ = true;
      return;
    }
  }
  // Without a gyroscope the magnetometer is the only heading source: a rejected update leaves the
  // KF's heading at its constant-rate extrapolation, right at rest but wrong within a fraction of a
  // second while the sensor turns. So the KF rejects a disturbed field only while it is not
  // turning (the accelerometer's rest test and a heading rate below the detector's turn-rate
  // threshold) and otherwise de-weights it (as past the rejection budget). A level turn that
  // starts inside a disturbance looks like rest to it: held until the rejection budget ends.
  // BROAD no-gyro heading RMSE: trial 02 5.44 -> 4.94 deg (the dip check on the KF's noisier down
  // estimate also flags undisturbed samples), trial 28 96.1 -> 74.15 deg.
  double variance_scale = md.variance_scale;
  if (md.reject) {
    if (uses_quaternion_filter()) return;
    const double turn_rate = std::abs(kf_.state().rate[HeadingKalmanFilter::kHeading]);
    if (rest_.at_rest() &&
        turn_rate < params_.mag_disturbance.new_reference_min_gyro_dps * kDegToRad)
      return;
    const double f = params_.mag_disturbance.rejection_factor;
    variance_scale = f * f;
  }
  const double dens = params_.filter == FilterKind::kKf ? params_.kf.heading_noise_density
                                                        : mag_heading_density(t_ns);
  if (uses_quaternion_filter() && params_.noise.mag_motion_rate_radps > 0.0 && rate.allFinite()) {
    const Eigen::Vector3d up = -down_in_body();
    const double d = (accel_.normalized() - up).norm();
    const double x = d * rate.norm() / params_.noise.mag_motion_rate_radps;
    variance_scale *= 1.0 + x * x;
  }
  const double variance = dens * dens / interval(mag_update_ns_, t_ns) * variance_scale;
  switch (params_.filter) {
    case FilterKind::kEkf:
      ekf_.update_mag_heading(m, variance);
      ekf_.rotate_heading(gyro_scale_.update(ekf_.last_heading_update(), rate.norm()));
      break;
    case FilterKind::kUkf:
      ukf_.update_mag_heading(m, variance);
      ukf_.rotate_heading(gyro_scale_.update(ukf_.last_heading_update(), rate.norm()));
      break;
    case FilterKind::kKf: {
      // The method: heading from the magnetometer rotated into the horizontal plane with the
      // accelerometer's roll and pitch (the newest tilt solution). (Using the filtered tilt
      // instead was worse on BROAD trial 02.)
      const double heading =
          TiltCompensator::tilt_compensated_heading(m, last_tilt_.roll, last_tilt_.pitch);
      kf_.update(HeadingKalmanFilter::kHeading, heading, variance);
      break;
    }
  }
}

bool AttitudeEstimator::mag_heading_rejected(const Eigen::Vector3d& m, double dt_mag,
                                             const Eigen::Vector3d& rate) {
  const Eigen::Vector3d m_world = magnetic_orientation() * m;
  const double horizontal = std::hypot(m_world.x(), m_world.y());
  // Near a magnetic pole (or with a field pointing down the body's vertical) there is no heading
  // to compare.
  const double innovation = horizontal > 0.05 * m.norm() ? -std::atan2(m_world.y(), m_world.x())
                                                         : std::numeric_limits<double>::quiet_NaN();
  return mag_heading_gate_.update(innovation, orientation_state().covariance(2, 2), rate, dt_mag)
      .reject;
}

AttitudeEstimate AttitudeEstimator::estimate() const {
  AttitudeEstimate e;
  e.filter = params_.filter;
  e.stamp_ns = state_ns_;
  std::uint32_t flags = 0;
  if (skipped_mask_ != 0) flags |= kFlagSampleSkipped;
  if (!mag_calibrated_) flags |= kFlagUncalibrated;
  if (!uses_quaternion_filter() || !gyro_fresh(state_ns_)) flags |= kFlagNoGyro;
  if (!std::isfinite(declination_rad_)) flags |= kFlagTrueHeadingInvalid;
  if (!initialized_) {
    e.flags = flags | kFlagInitializing;
    return e;
  }
  e.valid = true;
  if (rest_.at_rest()) flags |= kFlagAtRest;
  if (accel_disturbed_) flags |= kFlagAccelDisturbed;
  if (mag_disturbed_) flags |= kFlagMagDisturbed;
  e.flags = flags;
  if (uses_quaternion_filter()) {
    const OrientationFilterState& st =
        params_.filter == FilterKind::kEkf ? ekf_.state() : ukf_.state();
    AttitudeSigma sigma = attitude_sigma(st);
    const double floor = params_.heading_sigma_floor_deg * kDegToRad;
    sigma.heading = std::sqrt(sigma.heading * sigma.heading + floor * floor);
    set_attitude(e, st.orientation, euler_from_quaternion(st.orientation), sigma);
    e.gyro_bias_radps = st.gyro_bias;
    e.gyro_scale = gyro_scale_.state().scale;
  } else {
    set_kf_attitude(e, kf_.state());
  }
  const double since_init = static_cast<double>(state_ns_ - init_ns_) * kNsToS;
  if (since_init < params_.initialization_time_s ||
      e.heading_sigma_deg > params_.converged_heading_sigma_deg)
    e.flags |= kFlagInitializing;
  if (!state_is_sound()) {
    e.valid = false;
    e.diverged = true;
  }
  return e;
}

bool AttitudeEstimator::state_is_sound() const {
  // A covariance whose variances are not all positive and finite has lost the arithmetic (an
  // overflow, or cancellation once they exceed ~1e16 of the measurement's): its sigma would read
  // 0, full certainty.
  if (uses_quaternion_filter()) {
    const OrientationFilterState& st = orientation_state();
    const auto d = st.covariance.diagonal();
    return st.orientation.coeffs().allFinite() && d.allFinite() && (d.array() > 0.0).all();
  }
  const HeadingKalmanFilter::State& st = kf_.state();
  for (const Eigen::Matrix2d& p : st.covariance) {
    if (!p.allFinite() || !(p(0, 0) > 0.0) || !(p(1, 1) > 0.0)) return false;
  }
  return st.angle.allFinite() && st.rate.allFinite();
}

AttitudeEstimate AttitudeEstimator::smoothed_estimate(
    const AttitudeEstimate& forward, const HeadingKalmanFilter::State& smoothed) const {
  if (!forward.valid || !smoothed.initialized) return forward;
  AttitudeEstimate e = forward;
  e.flags &= ~static_cast<std::uint32_t>(kFlagInitializing);
  set_kf_attitude(e, smoothed);
  if (e.heading_sigma_deg > params_.converged_heading_sigma_deg) e.flags |= kFlagInitializing;
  return e;
}

void AttitudeEstimator::set_kf_attitude(AttitudeEstimate& e,
                                        const HeadingKalmanFilter::State& state) const {
  HeadingKalmanFilter kf(params_.kf);
  kf.set_state(state);
  EulerAngles angles;
  angles.heading = kf.heading();
  angles.pitch = kf.pitch();
  angles.roll = kf.roll();
  AttitudeSigma sigma;
  sigma.heading = kf.sigma(HeadingKalmanFilter::kHeading);
  sigma.pitch = kf.sigma(HeadingKalmanFilter::kPitch);
  sigma.roll = kf.sigma(HeadingKalmanFilter::kRoll);
  set_attitude(e, kf.orientation(), angles, sigma);
}

void AttitudeEstimator::set_attitude(AttitudeEstimate& e, const Eigen::Quaterniond& q_magnetic,
                                     const EulerAngles& angles, const AttitudeSigma& sigma) const {
  e.orientation_magnetic = q_magnetic;
  e.magnetic_heading_deg = angles.heading * kRadToDeg;
  e.pitch_deg = angles.pitch * kRadToDeg;
  e.roll_deg = angles.roll * kRadToDeg;
  e.heading_sigma_deg = sigma.heading * kRadToDeg;
  e.pitch_sigma_deg = sigma.pitch * kRadToDeg;
  e.roll_sigma_deg = sigma.roll * kRadToDeg;
  if (std::isfinite(declination_rad_)) {
    e.declination_deg = declination_rad_ * kRadToDeg;
    e.true_heading_deg = wrap_two_pi(angles.heading + declination_rad_) * kRadToDeg;
    e.orientation = quaternion_exp(Eigen::Vector3d(0.0, 0.0, declination_rad_)) * q_magnetic;
  } else {
    e.orientation = q_magnetic;
  }
  if (std::abs(e.pitch_deg) > params_.tilt.gimbal_threshold_deg)
    e.flags |= kFlagGimbal;
  else
    e.flags &= ~static_cast<std::uint32_t>(kFlagGimbal);
}

}  // namespace ecompass::fusion
