// Deterministic pseudo-random numbers for the simulator.
//
// The standard library's distributions are implementation-defined, so the same seed could give
// different noise with another standard library. This generator is fully specified here:
// xoshiro256** (Blackman & Vigna, "Scrambled linear pseudorandom number generators", 2018)
// seeded through splitmix64, and normal deviates by the Box-Muller transform.
#pragma once

#include <cstdint>

namespace ecompass::sim {

class Random {
 public:
  // Same seed, same sequence, on every platform.
  explicit Random(std::uint64_t seed = 0);

  // A generator for an independent stream derived from `seed` and a stream number, so that e.g.
  // the accelerometer's noise does not change when the magnetometer's rate changes.
  static Random stream(std::uint64_t seed, std::uint64_t stream_id);

  std::uint64_t next_u64();
  // Uniform in [0, 1), 53 random bits.
  double uniform();
  // Standard normal deviate (mean 0, standard deviation 1).
  double normal();

 private:
  std::uint64_t s_[4];
  bool has_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace ecompass::sim
