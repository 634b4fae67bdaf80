#include "ecompass/sim/earth_field.hpp"

#include <cmath>
#include <stdexcept>

namespace ecompass::sim {

Eigen::Vector3d earth_field_ned(const EarthFieldParams& p) {
  if (!std::isfinite(p.strength_ut) || p.strength_ut <= 0.0) {
    throw std::invalid_argument("earth field: strength must be > 0 uT");
  }
  if (!std::isfinite(p.dip_deg) || std::abs(p.dip_deg) > 90.0) {
    throw std::invalid_argument("earth field: dip must be within -90..90 deg");
  }
  if (!std::isfinite(p.declination_deg) || std::abs(p.declination_deg) > 180.0) {
    throw std::invalid_argument("earth field: declination must be within -180..180 deg");
  }
  constexpr double kDeg = M_PI / 180.0;
  const double i = p.dip_deg * kDeg, d = p.declination_deg * kDeg;
  return p.strength_ut *
         Eigen::Vector3d(std::cos(i) * std::cos(d), std::cos(i) * std::sin(d), std::sin(i));
}

}  // namespace ecompass::sim
