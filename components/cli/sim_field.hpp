// The simulator's Earth field at a place: strength, dip and declination from the World Magnetic
// Model, so that a simulated module measures the field the fusion expects there (`sim
// --position`, `reader --sim-position`, `demo --position`).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "ecompass/expected.hpp"
#include "ecompass/sim/earth_field.hpp"

namespace ecompass::cli {

struct Position {
  double latitude_deg = 0;   // -90..90
  double longitude_deg = 0;  // -360..360
  double height_m = 0;       // above the WGS84 ellipsoid, -11000..100000
};

// A position from LAT LON [HEIGHT_M]; an error naming `option` when the count or a range is
// wrong (the fusion's --position takes the same ranges, with the height required).
Expected<Position> position_from(const std::vector<double>& values, const char* option);

// The WMM field at `where` at `when_ns` (or at `decimal_year` when given); an error when the
// model cannot be loaded or the time is outside its validity.
Expected<sim::EarthFieldParams> field_at(const Position& where, std::int64_t when_ns,
                                         std::optional<double> decimal_year);

// Both: the field at the position LAT LON [HEIGHT_M] given to `option`.
Expected<sim::EarthFieldParams> field_at(const std::vector<double>& values, const char* option,
                                         std::int64_t when_ns);

}  // namespace ecompass::cli
