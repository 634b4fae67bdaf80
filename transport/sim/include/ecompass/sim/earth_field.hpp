// The Earth's magnetic field seen by the simulated module: a uniform field given by its total
// intensity, inclination (dip, positive down, as in the northern hemisphere) and declination
// (positive east of true north).
#pragma once

#include <Eigen/Core>

namespace ecompass::sim {

struct EarthFieldParams {
  // Total intensity, uT. The Earth's field is 25-65 uT at the surface.
  double strength_ut = 50.0;
  // Inclination, deg, -90..+90, positive when the field points below the horizontal.
  double dip_deg = 60.0;
  // Declination, deg, -180..+180, positive when magnetic north is east of true north.
  double declination_deg = 0.0;
};

// Field vector in NED, uT: F (cos I cos D, cos I sin D, sin I). Throws std::invalid_argument for
// a strength <= 0 or non-finite, a dip outside -90..90 or a declination outside -180..180.
Eigen::Vector3d earth_field_ned(const EarthFieldParams& params);

}  // namespace ecompass::sim
