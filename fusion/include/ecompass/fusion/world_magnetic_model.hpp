// Declination (and the expected field) from position with the World Magnetic Model, through
// GeographicLib's MagneticModel. The model data is "World Magnetic Model 2025, NOAA NCEI / BGS"
// (public domain), shipped in deploy/wmm/ in GeographicLib's .wmm/.wmm.cof format
// (deploy/wmm/cof_to_geographiclib.py converts NOAA's COF file).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "ecompass/expected.hpp"

namespace GeographicLib {
class MagneticModel;
}

namespace ecompass::fusion {

struct GeomagneticField {
  double declination_deg = 0.0;  // east of true north positive
  double inclination_deg = 0.0;  // dip, positive down
  double total_nT = 0.0;         // F
  double horizontal_nT = 0.0;    // H
  double north_nT = 0.0, east_nT = 0.0, down_nT = 0.0;
};

class WorldMagneticModel {
 public:
  // Loads model `name` (file NAME.wmm and NAME.wmm.cof) from `directory`; an empty directory
  // means default_directory(). The error names the file.
  static Expected<WorldMagneticModel> load(const std::string& directory = {},
                                           const std::string& name = "wmm2025");
  // $ECOMPASS_WMM_DIR if set, else the deploy/wmm directory of this source tree.
  static std::string default_directory();

  // Field at a decimal year, geodetic latitude/longitude (deg) and height above the WGS-84
  // ellipsoid (m). Outside the model's validity (years, heights) the value is extrapolated;
  // check valid_for().
  GeomagneticField field(double decimal_year, double latitude_deg, double longitude_deg,
                         double height_m) const;
  bool valid_for(double decimal_year) const;
  std::string description() const;

 private:
  std::shared_ptr<const GeographicLib::MagneticModel> model_;
};

// Decimal year (e.g. 2026.95) of a time in nanoseconds since the Unix epoch (UTC).
double decimal_year_from_unix_ns(std::int64_t t_ns);

}  // namespace ecompass::fusion
