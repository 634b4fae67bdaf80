// First-order low-pass shared by the detectors.
#pragma once

#include <cmath>

namespace ecompass::fusion {

// Gain of a first-order low-pass with time constant `tau` (s) for a step of `dt` (s):
// y += lowpass_gain(dt, tau) * (x - y). Exact for any step; tau <= 0 passes x through.
inline double lowpass_gain(double dt, double tau) {
  return tau > 0.0 ? 1.0 - std::exp(-dt / tau) : 1.0;
}

}  // namespace ecompass::fusion
