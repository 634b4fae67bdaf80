#include "sim_field.hpp"

#include <cmath>
#include <vector>

#include "ecompass/fusion/world_magnetic_model.hpp"

namespace ecompass::cli {

Expected<Position> position_from(const std::vector<double>& v, const char* option) {
  if (v.size() != 2 && v.size() != 3)
    return Unexpected(std::string(option) + ": expected LAT LON or LAT LON HEIGHT_M (deg, deg, m)");
  const Position p{v[0], v[1], v.size() > 2 ? v[2] : 0.0};
  if (!(std::abs(p.latitude_deg) <= 90.0) || !(std::abs(p.longitude_deg) <= 360.0) ||
      !(p.height_m >= -11000.0 && p.height_m <= 1e5)) {
    return Unexpected(std::string(option) +
                      ": latitude must be within -90..90 deg, longitude -360..360 deg, height "
                      "-11000..100000 m");
  }
  return p;
}

Expected<sim::EarthFieldParams> field_at(const Position& where, std::int64_t when_ns,
                                         std::optional<double> decimal_year) {
  auto wmm = fusion::WorldMagneticModel::load();
  if (!wmm) return Unexpected(wmm.error());
  const double year = decimal_year.value_or(fusion::decimal_year_from_unix_ns(when_ns));
  if (!wmm->valid_for(year))
    return Unexpected("year " + std::to_string(year) + ": outside the validity of " +
                      wmm->description());
  const fusion::GeomagneticField f =
      wmm->field(year, where.latitude_deg, where.longitude_deg, where.height_m);
  return sim::EarthFieldParams{f.total_nT * 1e-3, f.inclination_deg, f.declination_deg};
}

Expected<sim::EarthFieldParams> field_at(const std::vector<double>& values, const char* option,
                                         std::int64_t when_ns) {
  const auto where = position_from(values, option);
  if (!where) return Unexpected(where.error());
  return field_at(*where, when_ns, std::nullopt);
}

}  // namespace ecompass::cli
