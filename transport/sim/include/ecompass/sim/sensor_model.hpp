// Error model of one 3-axis MEMS sensor: turn-on bias, bias instability (first-order
// Gauss-Markov), bias random walk and white noise, per axis and independent between axes.
// Quantisation is not applied here: it comes from the DBC scaling when a sample is encoded.
//
// Discrete white noise of a continuous density N (unit/sqrt(Hz)) sampled at f: sigma = N sqrt(f);
// a random walk of density K (unit/sqrt(s)) grows by K sqrt(dt) per step (the conventions of the
// Kalibr IMU noise model, github.com/ethz-asl/kalibr/wiki/IMU-Noise-Model, and IEEE Std 952).
#pragma once

#include <Eigen/Core>

#include "ecompass/sim/random.hpp"

namespace ecompass::sim {

struct NoiseParams {
  // White noise density, unit/sqrt(Hz) (unit: m/s^2, rad/s or uT).
  double white_noise_density = 0.0;
  // Standard deviation of the constant bias drawn once at start (from the seed), unit.
  double turn_on_bias_sigma = 0.0;
  // Steady-state standard deviation of the bias instability process, unit, and its correlation
  // time, s (first-order Gauss-Markov).
  double bias_instability_sigma = 0.0;
  double bias_correlation_time_s = 100.0;
  // Bias random walk density, unit/sqrt(s).
  double bias_random_walk = 0.0;
};

// Defaults: figures of a consumer MEMS IMU and magnetometer (orders of magnitude of the
// ICM-42688-P, BMI088 and LIS3MDL datasheets).
NoiseParams default_accel_noise();  // 1.2e-3 m/s^2/sqrt(Hz), bias 0.02 m/s^2, BI 5e-4 m/s^2
NoiseParams default_gyro_noise();   // 8.7e-5 rad/s/sqrt(Hz) (0.005 deg/s/sqrt(Hz)), bias 0.3 deg/s
NoiseParams default_mag_noise();    // 0.03 uT/sqrt(Hz) (0.3 uT rms at 100 Hz), no bias (see iron)

class SensorNoise {
 public:
  // `rate_hz` > 0 sets the step of the bias processes and the white-noise sigma.
  SensorNoise(const NoiseParams& params, double rate_hz, Random rng);

  // Advances the bias processes by one sample period and returns clean + bias + white noise.
  Eigen::Vector3d measure(const Eigen::Vector3d& clean);
  // Current total bias (turn-on + instability + random walk), unit.
  Eigen::Vector3d bias() const { return turn_on_ + instability_ + walk_; }

 private:
  NoiseParams params_;
  Random rng_;
  double white_sigma_, walk_step_, gm_decay_, gm_drive_;
  Eigen::Vector3d turn_on_, instability_, walk_;
  Eigen::Vector3d normal3();
};

}  // namespace ecompass::sim
