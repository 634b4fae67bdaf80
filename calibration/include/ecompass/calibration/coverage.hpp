// Sphere coverage in equal-area bins (the fraction of directions seen).
#pragma once

#include <Eigen/Core>
#include <vector>

namespace ecompass::calibration {

// Bins: kCoverageBands bands of equal height in z (equal height = equal area, Archimedes) times
// kCoverageSectors equal longitude sectors: 128 cells of about 18 x 18 deg.
inline constexpr int kCoverageBands = 8;
inline constexpr int kCoverageSectors = 16;

// Equal-area bin index in [0, kCoverageBands * kCoverageSectors) of a direction (any length > 0).
int coverage_bin(const Eigen::Vector3d& direction);

// Percentage of bins hit by `directions` (vectors of any non-zero length).
double coverage_percent(const std::vector<Eigen::Vector3d>& directions);

}  // namespace ecompass::calibration
