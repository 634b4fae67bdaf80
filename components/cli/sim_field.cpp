#include "sim_field.hpp"

#include <cmath>
#include <vector>

#include "ecompass/fusion/world_magnetic_model.hpp"

namespace ecompass::cli {

std::optional<Position> position_from(const std::vector<double>& v, const char* option,
                                      std::string& error) {
  if (v.size() != 2 && v.size() != 3) {
    error = std::string(option) + ": expected LAT LON or LAT LON HEIGHT_M (deg, deg, m)";
    return std::nullopt;
  }
  const Position p{v[0], v[1], v.size() > 2 ? v[2] : 0.0};
  if (!(std::abs(p.latitude_deg) <= 90.0) || !(std::abs(p.longitude_deg) <= 360.0) ||
      !(p.height_m >= -11000.0 && p.height_m <= 1e5)) {
    error = std::string(option) +
            ": latitude must be within -90..90 deg, longitude -360..360 deg, height "
            "-11000..100000 m";
    return std::nullopt;
  }
  return p;
}

std::optional<sim::EarthFieldParams> field_at(const Position& where, std::int64_t when_ns,
                                              std::optional<double> decimal_year,
                                              std::string& error) {
  auto wmm = fusion::WorldMagneticModel::load(error);
  if (!wmm) return std::nullopt;
  const double year = decimal_year.value_or(fusion::decimal_year_from_unix_ns(when_ns));
  if (!wmm->valid_for(year)) {
    error = "year " + std::to_string(year) + ": outside the validity of " + wmm->description();
    return std::nullopt;
  }
  const fusion::GeomagneticField f =
      wmm->field(year, where.latitude_deg, where.longitude_deg, where.height_m);
  return sim::EarthFieldParams{f.total_nT * 1e-3, f.inclination_deg, f.declination_deg};
}

}  // namespace ecompass::cli
