#include "ecompass/fusion/world_magnetic_model.hpp"

#include <GeographicLib/MagneticModel.hpp>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <exception>

#include "ecompass/data_dir.hpp"

#ifndef ECOMPASS_WMM_DIR
#define ECOMPASS_WMM_DIR "deploy/wmm"
#endif

namespace ecompass::fusion {

std::string WorldMagneticModel::default_directory() {
  const char* env = std::getenv("ECOMPASS_WMM_DIR");
  if (env != nullptr && *env != '\0') return env;
  return data_dir("wmm", ECOMPASS_WMM_DIR, "wmm2025.wmm");
}

Expected<WorldMagneticModel> WorldMagneticModel::load(const std::string& directory,
                                                      const std::string& name) {
  const std::string dir = directory.empty() ? default_directory() : directory;
  try {
    WorldMagneticModel m;
    m.model_ = std::make_shared<const GeographicLib::MagneticModel>(name, dir);
    return m;
  } catch (const std::exception& e) {
    return Unexpected("cannot load magnetic model " + dir + "/" + name + ".wmm: " + e.what());
  }
}

GeomagneticField WorldMagneticModel::field(double year, double lat, double lon, double h) const {
  double bx = 0, by = 0, bz = 0;  // east, north, up (nT)
  (*model_)(year, lat, lon, h, bx, by, bz);
  double hh = 0, f = 0, d = 0, i = 0;
  GeographicLib::MagneticModel::FieldComponents(bx, by, bz, hh, f, d, i);
  GeomagneticField out;
  out.declination_deg = d;
  out.inclination_deg = i;
  out.total_nT = f;
  out.horizontal_nT = hh;
  out.north_nT = by;
  out.east_nT = bx;
  out.down_nT = -bz;
  return out;
}

bool WorldMagneticModel::valid_for(double year) const {
  return year >= model_->MinTime() && year <= model_->MaxTime();
}

std::string WorldMagneticModel::description() const {
  return model_->Description();
}

double decimal_year_from_unix_ns(std::int64_t t_ns) {
  const std::time_t secs = static_cast<std::time_t>(t_ns / 1000000000);
  std::tm tm{};
  gmtime_r(&secs, &tm);
  const int year = tm.tm_year + 1900;
  auto start_of = [](int y) {
    std::tm t{};
    t.tm_year = y - 1900;
    t.tm_mday = 1;
    return static_cast<double>(timegm(&t));
  };
  const double t0 = start_of(year), t1 = start_of(year + 1);
  const double t = static_cast<double>(t_ns) * 1e-9;
  return year + (t - t0) / (t1 - t0);
}

}  // namespace ecompass::fusion
