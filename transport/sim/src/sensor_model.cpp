#include "ecompass/sim/sensor_model.hpp"

#include <cmath>
#include <stdexcept>

namespace ecompass::sim {

NoiseParams default_accel_noise() {
  NoiseParams p;
  p.white_noise_density = 120e-6 * 9.80665;  // 120 ug/sqrt(Hz)
  p.turn_on_bias_sigma = 0.02;               // ~2 mg
  p.bias_instability_sigma = 5e-4;           // ~50 ug
  p.bias_correlation_time_s = 100.0;
  p.bias_random_walk = 1e-4;
  return p;
}

NoiseParams default_gyro_noise() {
  constexpr double kDeg = M_PI / 180.0;
  NoiseParams p;
  p.white_noise_density = 0.005 * kDeg;            // 0.005 deg/s/sqrt(Hz)
  p.turn_on_bias_sigma = 0.3 * kDeg;               // 0.3 deg/s
  p.bias_instability_sigma = 5.0 / 3600.0 * kDeg;  // 5 deg/h
  p.bias_correlation_time_s = 100.0;
  p.bias_random_walk = 1e-5;
  return p;
}

NoiseParams default_mag_noise() {
  NoiseParams p;
  p.white_noise_density = 0.03;  // uT/sqrt(Hz): 0.3 uT rms at 100 Hz
  return p;
}

SensorNoise::SensorNoise(const NoiseParams& params, double rate_hz, Random rng)
    : params_(params), rng_(rng) {
  if (!(rate_hz > 0.0) || !std::isfinite(rate_hz)) {
    throw std::invalid_argument("sensor noise: rate must be > 0 Hz");
  }
  if (params.white_noise_density < 0.0 || params.turn_on_bias_sigma < 0.0 ||
      params.bias_instability_sigma < 0.0 || params.bias_random_walk < 0.0 ||
      !(params.bias_correlation_time_s > 0.0)) {
    throw std::invalid_argument(
        "sensor noise: densities and sigmas must be >= 0, correlation time > 0 s");
  }
  const double dt = 1.0 / rate_hz;
  white_sigma_ = params.white_noise_density * std::sqrt(rate_hz);
  walk_step_ = params.bias_random_walk * std::sqrt(dt);
  gm_decay_ = std::exp(-dt / params.bias_correlation_time_s);
  gm_drive_ = params.bias_instability_sigma * std::sqrt(1.0 - gm_decay_ * gm_decay_);
  turn_on_ = params.turn_on_bias_sigma * normal3();
  instability_ = params.bias_instability_sigma * normal3();  // start in steady state
  walk_.setZero();
}

Eigen::Vector3d SensorNoise::normal3() {
  const double x = rng_.normal();
  const double y = rng_.normal();
  const double z = rng_.normal();
  return {x, y, z};
}

Eigen::Vector3d SensorNoise::measure(const Eigen::Vector3d& clean) {
  instability_ = gm_decay_ * instability_ + gm_drive_ * normal3();
  walk_ += walk_step_ * normal3();
  return clean + bias() + white_sigma_ * normal3();
}

}  // namespace ecompass::sim
