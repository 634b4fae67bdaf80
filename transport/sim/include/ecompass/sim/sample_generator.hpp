// The physical model of the reference sensor module: a trajectory, the Earth field, hard and soft
// iron, MEMS noise and one sample rate per sensor, producing time-ordered sensor samples (body
// frame, physical units) and the ground truth at any time. No CAN here: FrameGenerator
// (frame_generator.hpp) encodes these samples into the module's frames.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "ecompass/sim/earth_field.hpp"
#include "ecompass/sim/random.hpp"
#include "ecompass/sim/sensor_model.hpp"
#include "ecompass/sim/trajectory.hpp"

namespace ecompass::sim {

enum class SensorKind { kAccel = 0, kGyro = 1, kMag = 2 };

// A transient magnetic disturbance (a passing truck, a steel bridge): `field_ned_ut` added to the
// Earth field with a raised-cosine envelope (0 at both ends, full at the middle) from `start_s`
// for `duration_s`. For testing disturbance detection; the truth records it.
struct MagneticDisturbance {
  double start_s = 0.0;
  double duration_s = 1.0;  // > 0
  Eigen::Vector3d field_ned_ut = Eigen::Vector3d::Zero();
};
const char* sensor_name(SensorKind kind);  // "accel", "gyro", "mag"

struct SimParams {
  TrajectoryParams trajectory;
  EarthFieldParams field;
  // Transient disturbances; none by default. The `vehicle` scenario adds its own
  // (vehicle_field_events) to these.
  std::vector<MagneticDisturbance> disturbances;

  // Sample rates, Hz (> 0). The sample period is rounded to whole nanoseconds, so sensors
  // whose rates divide each other share sample instants exactly.
  double accel_rate_hz = 200.0;
  double gyro_rate_hz = 200.0;
  double mag_rate_hz = 100.0;

  // Sensor errors. Defaults give calibration real work: a hard-iron offset of about 37 uT and a
  // soft-iron matrix with a few percent of scale and cross-coupling (symmetric, positive
  // definite). measured_mag = soft_iron * field_body + hard_iron + noise.
  NoiseParams accel_noise = default_accel_noise();
  NoiseParams gyro_noise = default_gyro_noise();
  NoiseParams mag_noise = default_mag_noise();
  Eigen::Vector3d hard_iron_ut{18.0, -9.5, 31.0};
  Eigen::Matrix3d soft_iron = (Eigen::Matrix3d() << 1.06, 0.03, -0.02,  //
                               0.03, 0.97, 0.04,                        //
                               -0.02, 0.04, 1.01)
                                  .finished();
  // false: samples are the ideal values (no noise, bias, hard or soft iron).
  bool sensor_errors = true;

  // Gravity magnitude, m/s^2 (standard gravity, NED down).
  double gravity_m_s2 = 9.80665;
  // Noise seed: same seed and parameters, same samples.
  std::uint64_t seed = 1;
  // Time of t = 0, ns since the epoch (stamp_ns = start_ns + t).
  std::int64_t start_ns = 0;
};

// Sample rates as a user gives them, Hz; unset: the reference module's. Shared by `ecompass
// sim` and `ecompass reader --sim`, which must simulate the same module.
struct SampleRateOptions {
  std::optional<double> accel_hz;  // unset: 200
  std::optional<double> gyro_hz;   // unset: the accelerometer's
  std::optional<double> mag_hz;    // unset: 100, or with CAN FD frames the accelerometer's (one
                                   // frame carries all three sensors sampled together)
};
void set_sample_rates(SimParams& p, const SampleRateOptions& rates, bool fd);

struct SensorSample {
  SensorKind kind = SensorKind::kAccel;
  std::uint64_t index = 0;    // sample number of this sensor, from 0
  std::int64_t stamp_ns = 0;  // start_ns + t
  double t_s = 0.0;           // s since the start of the scenario
  // What the module measures, body frame: specific force m/s^2, rate rad/s, field uT (with
  // bias, noise and, for the magnetometer, hard and soft iron).
  Eigen::Vector3d value = Eigen::Vector3d::Zero();
  // The error-free quantity in the body frame: specific force, body rate, Earth field.
  Eigen::Vector3d ideal = Eigen::Vector3d::Zero();
};

struct TruthSample {
  double t_s = 0.0;
  std::int64_t stamp_ns = 0;
  TrajectoryState motion;
  Eigen::Vector3d field_ned = Eigen::Vector3d::Zero();            // Earth field, uT
  Eigen::Vector3d disturbance_ned = Eigen::Vector3d::Zero();      // disturbance on top of it, uT
  Eigen::Vector3d field_body = Eigen::Vector3d::Zero();           // Earth field + disturbance, uT
  Eigen::Vector3d specific_force_body = Eigen::Vector3d::Zero();  // m/s^2, (0,0,-g) level, still
  double heading_deg = 0.0;                                       // true heading, [0, 360)
  double magnetic_heading_deg = 0.0;                              // heading - declination, [0, 360)
  double pitch_deg = 0.0;
  double roll_deg = 0.0;
};

class SampleGenerator {
 public:
  // Throws std::invalid_argument naming a bad parameter.
  explicit SampleGenerator(const SimParams& params);

  // The next sample in time order (ties: accel, gyro, mag), or nullopt once every sensor has
  // produced its samples with t < duration.
  std::optional<SensorSample> next_sample();
  // Time of the sample next_sample() would return, or nullopt at the end.
  std::optional<std::int64_t> next_stamp_ns() const;

  // Ground truth at t, s since the start.
  TruthSample truth(double t_s) const;

  const SimParams& params() const { return params_; }
  const Trajectory& trajectory() const { return *trajectory_; }
  std::int64_t period_ns(SensorKind kind) const { return period_ns_[static_cast<int>(kind)]; }
  // Current total bias of a sensor (mag: hard iron excluded), in its unit.
  Eigen::Vector3d bias(SensorKind kind) const;

 private:
  SimParams params_;
  std::unique_ptr<Trajectory> trajectory_;
  Eigen::Vector3d field_ned_;
  std::int64_t duration_ns_;
  std::int64_t period_ns_[3];
  std::uint64_t next_index_[3] = {0, 0, 0};
  SensorNoise noise_[3];
};

}  // namespace ecompass::sim
