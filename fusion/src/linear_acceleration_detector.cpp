#include "ecompass/fusion/linear_acceleration_detector.hpp"

#include <cmath>

namespace ecompass::fusion {

LinearAccelerationResult detect_linear_acceleration(const Eigen::Vector3d& f,
                                                    const LinearAccelerationParams& params) {
  LinearAccelerationResult r;
  const double excess = std::abs(f.norm() - params.gravity_mps2);
  if (!std::isfinite(excess)) {
    r.disturbed = true;
    r.added_variance = 1e6;
    return r;
  }
  r.disturbed = excess > params.tolerance_mps2;
  const double angle = excess / params.gravity_mps2;
  r.added_variance = params.weight * angle * angle;
  return r;
}

}  // namespace ecompass::fusion
