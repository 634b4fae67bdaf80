#include "ecompass/calibration/coverage.hpp"

#include <algorithm>
#include <cmath>

namespace ecompass::calibration {

int coverage_bin(const Eigen::Vector3d& direction) {
  const Eigen::Vector3d u = direction.normalized();
  // Equal-height bands in z have equal area on the unit sphere.
  int band = static_cast<int>(std::floor((u.z() + 1.0) * 0.5 * kCoverageBands));
  band = std::clamp(band, 0, kCoverageBands - 1);
  const double lon = std::atan2(u.y(), u.x());  // (-pi, pi]
  int sector = static_cast<int>(std::floor((lon + M_PI) / (2.0 * M_PI) * kCoverageSectors));
  sector = std::clamp(sector, 0, kCoverageSectors - 1);
  return band * kCoverageSectors + sector;
}

double coverage_percent(const std::vector<Eigen::Vector3d>& directions) {
  std::vector<bool> hit(kCoverageBands * kCoverageSectors, false);
  for (const auto& d : directions) {
    if (!d.allFinite() || d.norm() <= 0.0) continue;
    hit[static_cast<std::size_t>(coverage_bin(d))] = true;
  }
  const auto n = std::count(hit.begin(), hit.end(), true);
  return 100.0 * static_cast<double>(n) / static_cast<double>(hit.size());
}

}  // namespace ecompass::calibration
