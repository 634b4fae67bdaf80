// First-order low-pass shared by the detectors.
#pragma once

#include <cmath>

namespace ecompass::fusion {

// Gain of a first-order low-pass with time constant `tau` (s) for a step of `dt` (s):
// y += lowpass_gain(dt, tau) * (x - y). Exact for any step; tau <= 0 passes x through.
// For steps short against tau (every sensor sample: dt / tau <= 0.07 at 286 Hz and tau 0.05 s)
// 1 - exp(-x) is its Taylor series to x^8 (relative error below 3e-14 for x < 0.1), which spares
// an exp per low-pass per sample.
inline double lowpass_gain(double dt, double tau) {
  if (!(tau > 0.0)) return 1.0;
  const double x = dt / tau;
  if (x >= 0.0 && x < 0.1)
    return x *
           (1.0 -
            x / 2.0 *
                (1.0 -
                 x / 3.0 *
                     (1.0 -
                      x / 4.0 *
                          (1.0 - x / 5.0 * (1.0 - x / 6.0 * (1.0 - x / 7.0 * (1.0 - x / 8.0)))))));
  return 1.0 - std::exp(-x);
}

}  // namespace ecompass::fusion
