#include "ecompass/sim/sample_generator.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "ecompass/sim/vehicle_drive.hpp"

namespace ecompass::sim {
namespace {

constexpr double kRad = 180.0 / M_PI;

double wrap_360(double deg) {
  double d = std::fmod(deg, 360.0);
  if (d < 0.0) d += 360.0;
  if (d >= 360.0) d -= 360.0;  // fmod of a tiny negative number plus 360
  return d;
}

double checked_rate(double rate_hz, const char* name) {
  if (!std::isfinite(rate_hz) || rate_hz <= 0.0 || rate_hz > 100000.0) {
    throw std::invalid_argument(std::string("simulator: ") + name +
                                " rate must be within (0, 100000] Hz");
  }
  return rate_hz;
}

const SimParams& validated(const SimParams& p) {
  checked_rate(p.accel_rate_hz, "accelerometer");
  checked_rate(p.gyro_rate_hz, "gyroscope");
  checked_rate(p.mag_rate_hz, "magnetometer");
  if (!p.hard_iron_ut.allFinite()) throw std::invalid_argument("simulator: hard iron not finite");
  if (!p.soft_iron.allFinite() || std::abs(p.soft_iron.determinant()) < 1e-6) {
    throw std::invalid_argument("simulator: soft-iron matrix must be finite and invertible");
  }
  if (!(p.gravity_m_s2 > 0.0)) throw std::invalid_argument("simulator: gravity must be > 0");
  for (const auto& d : p.disturbances) {
    if (!std::isfinite(d.start_s) || !(d.duration_s > 0.0) || !d.field_ned_ut.allFinite()) {
      throw std::invalid_argument(
          "simulator: a magnetic disturbance needs a finite start, a duration > 0 s and a finite "
          "field");
    }
  }
  if (!(p.trajectory.duration_s > 0.0) || p.trajectory.duration_s > 1e7) {
    throw std::invalid_argument("simulator: duration must be within (0, 1e7] s");
  }
  return p;
}

std::int64_t period_of(double rate_hz) {
  return std::llround(1e9 / rate_hz);
}

SimParams with_scenario_disturbances(const SimParams& params) {
  SimParams p = params;
  if (p.trajectory.scenario == Scenario::kVehicle) {
    for (const ScenarioFieldEvent& e : vehicle_field_events(p.trajectory.duration_s))
      p.disturbances.push_back({e.start_s, e.duration_s, e.field_ned_ut});
  }
  return p;
}

}  // namespace

void set_sample_rates(SimParams& p, const SampleRateOptions& rates, bool fd) {
  p.accel_rate_hz = rates.accel_hz.value_or(200.0);
  p.gyro_rate_hz = rates.gyro_hz.value_or(p.accel_rate_hz);
  p.mag_rate_hz = rates.mag_hz.value_or(fd ? p.accel_rate_hz : 100.0);
}

const char* sensor_name(SensorKind kind) {
  switch (kind) {
    case SensorKind::kAccel:
      return "accel";
    case SensorKind::kGyro:
      return "gyro";
    case SensorKind::kMag:
      return "mag";
  }
  return "unknown";
}

SampleGenerator::SampleGenerator(const SimParams& params)
    : params_(validated(with_scenario_disturbances(params))),
      trajectory_(make_trajectory(params.trajectory)),
      field_ned_(earth_field_ned(params.field)),
      duration_ns_(std::llround(params.trajectory.duration_s * 1e9)),
      period_ns_{period_of(params.accel_rate_hz), period_of(params.gyro_rate_hz),
                 period_of(params.mag_rate_hz)},
      noise_{SensorNoise(params.accel_noise, params.accel_rate_hz, Random::stream(params.seed, 0)),
             SensorNoise(params.gyro_noise, params.gyro_rate_hz, Random::stream(params.seed, 1)),
             SensorNoise(params.mag_noise, params.mag_rate_hz, Random::stream(params.seed, 2))} {}

std::optional<std::int64_t> SampleGenerator::next_stamp_ns() const {
  std::optional<std::int64_t> best;
  for (int k = 0; k < 3; ++k) {
    const std::int64_t t = static_cast<std::int64_t>(next_index_[k]) * period_ns_[k];
    if (t < duration_ns_ && (!best || t < *best)) best = t;
  }
  if (best) *best += params_.start_ns;
  return best;
}

std::optional<SensorSample> SampleGenerator::next_sample() {
  int kind = -1;
  std::int64_t t_ns = 0;
  for (int k = 0; k < 3; ++k) {
    const std::int64_t t = static_cast<std::int64_t>(next_index_[k]) * period_ns_[k];
    if (t < duration_ns_ && (kind < 0 || t < t_ns)) {
      kind = k;
      t_ns = t;
    }
  }
  if (kind < 0) return std::nullopt;

  SensorSample s;
  s.kind = static_cast<SensorKind>(kind);
  s.index = next_index_[kind]++;
  s.stamp_ns = params_.start_ns + t_ns;
  s.t_s = static_cast<double>(t_ns) * 1e-9;
  const TruthSample truth_now = truth(s.t_s);
  switch (s.kind) {
    case SensorKind::kAccel:
      s.ideal = truth_now.specific_force_body;
      break;
    case SensorKind::kGyro:
      s.ideal = truth_now.motion.omega_b;
      break;
    case SensorKind::kMag:
      s.ideal = truth_now.field_body;
      break;
  }
  Eigen::Vector3d distorted = s.ideal;
  if (s.kind == SensorKind::kMag) {
    distorted = params_.soft_iron * s.ideal + params_.hard_iron_ut;
  }
  // The noise processes always advance, so switching errors off changes nothing else.
  const Eigen::Vector3d noisy = noise_[kind].measure(distorted);
  s.value = params_.sensor_errors ? noisy : s.ideal;
  return s;
}

TruthSample SampleGenerator::truth(double t_s) const {
  TruthSample out;
  out.t_s = t_s;
  out.stamp_ns = params_.start_ns + std::llround(t_s * 1e9);
  out.motion = trajectory_->state(t_s);
  const Eigen::Matrix3d r_nb = out.motion.q_nb.toRotationMatrix();
  out.field_ned = field_ned_;
  for (const auto& d : params_.disturbances) {
    const double u = (t_s - d.start_s) / d.duration_s;
    if (u > 0.0 && u < 1.0) {
      out.disturbance_ned += 0.5 * (1.0 - std::cos(2.0 * M_PI * u)) * d.field_ned_ut;
    }
  }
  out.field_body = r_nb.transpose() * (field_ned_ + out.disturbance_ned);
  // Specific force: what an accelerometer measures, f = R^T (a - g), g = (0, 0, +g) in NED.
  out.specific_force_body =
      r_nb.transpose() * (out.motion.accel_n - Eigen::Vector3d(0.0, 0.0, params_.gravity_m_s2));
  out.heading_deg = wrap_360(out.motion.yaw * kRad);
  out.magnetic_heading_deg = wrap_360(out.heading_deg - params_.field.declination_deg);
  out.pitch_deg = out.motion.pitch * kRad;
  out.roll_deg = std::remainder(out.motion.roll * kRad, 360.0);
  return out;
}

Eigen::Vector3d SampleGenerator::bias(SensorKind kind) const {
  return noise_[static_cast<int>(kind)].bias();
}

}  // namespace ecompass::sim
