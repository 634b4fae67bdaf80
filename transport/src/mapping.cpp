#include "ecompass/transport/mapping.hpp"

#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace ecompass::transport {

const char* to_string(SensorKind kind) {
  switch (kind) {
    case SensorKind::kMag: return "mag";
    case SensorKind::kAccel: return "accel";
    case SensorKind::kGyro: return "gyro";
  }
  return "?";
}

std::optional<SensorKind> parse_sensor_kind(std::string_view t) {
  if (t == "mag" || t == "magnetometer") return SensorKind::kMag;
  if (t == "accel" || t == "accelerometer" || t == "acc") return SensorKind::kAccel;
  if (t == "gyro" || t == "gyroscope" || t == "gyr") return SensorKind::kGyro;
  return std::nullopt;
}

std::optional<double> unit_scale_to_si(SensorKind kind, std::string_view u) {
  constexpr double kStandardGravity = 9.80665;  // m/s^2 per g (CGPM 1901)
  constexpr double kPi = 3.14159265358979323846;
  switch (kind) {
    case SensorKind::kMag:
      if (u == "uT" || u == "µT" || u == "microtesla") return 1.0;
      if (u == "nT") return 1e-3;
      if (u == "mT") return 1e3;
      if (u == "T") return 1e6;
      if (u == "G" || u == "gauss" || u == "Gs") return 100.0;  // 1 G = 1e-4 T
      if (u == "mG" || u == "mGs") return 0.1;                 // milligauss
      return std::nullopt;
    case SensorKind::kAccel:
      if (u == "m/s^2" || u == "m/s2" || u == "m/s²") return 1.0;
      if (u == "g" || u == "G") return kStandardGravity;
      if (u == "mg" || u == "mG") return kStandardGravity * 1e-3;  // milli-g
      return std::nullopt;
    case SensorKind::kGyro:
      if (u == "rad/s") return 1.0;
      if (u == "mrad/s") return 1e-3;
      if (u == "deg/s" || u == "dps" || u == "°/s") return kPi / 180.0;
      if (u == "mdps" || u == "mdeg/s") return kPi / 180.0 * 1e-3;
      return std::nullopt;
  }
  return std::nullopt;
}

Eigen::Matrix3d rotation_from_rpy_deg(double roll_deg, double pitch_deg, double yaw_deg) {
  const double d = 3.14159265358979323846 / 180.0;
  return (Eigen::AngleAxisd(yaw_deg * d, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(pitch_deg * d, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll_deg * d, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

namespace {

struct MappingError {
  std::string where;
  std::string what;
};

[[noreturn]] void fail(const std::string& where, const std::string& what) {
  throw MappingError{where, what};
}

std::string mark(const YAML::Node& n) {
  const auto m = n.Mark();
  return m.line >= 0 ? " (line " + std::to_string(m.line + 1) + ")" : "";
}

template <typename T>
T as(const YAML::Node& n, const std::string& where) {
  try {
    return n.as<T>();
  } catch (const YAML::Exception&) {
    fail(where, "wrong type or value" + mark(n));
  }
}

Eigen::Matrix3d parse_mounting(const YAML::Node& n, const std::string& where) {
  if (!n.IsMap()) fail(where, "must be a map with `matrix` or `rpy_deg`" + mark(n));
  Eigen::Matrix3d m;
  if (n["matrix"]) {
    const auto& rows = n["matrix"];
    if (!rows.IsSequence() || rows.size() != 3) fail(where + ".matrix", "must be 3 rows" + mark(rows));
    for (int r = 0; r < 3; ++r) {
      const auto& row = rows[static_cast<std::size_t>(r)];
      if (!row.IsSequence() || row.size() != 3)
        fail(where + ".matrix", "row " + std::to_string(r) + " must have 3 numbers" + mark(row));
      for (int c = 0; c < 3; ++c)
        m(r, c) = as<double>(row[static_cast<std::size_t>(c)], where + ".matrix");
    }
  } else if (n["rpy_deg"]) {
    const auto& v = n["rpy_deg"];
    if (!v.IsSequence() || v.size() != 3) fail(where + ".rpy_deg", "must be [roll, pitch, yaw]" + mark(v));
    m = rotation_from_rpy_deg(as<double>(v[0], where), as<double>(v[1], where), as<double>(v[2], where));
  } else {
    fail(where, "needs `matrix` or `rpy_deg`" + mark(n));
  }
  if (!m.allFinite() || (m * m.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6 ||
      std::abs(m.determinant() - 1.0) > 1e-6)
    fail(where, "is not a rotation (orthonormal with determinant +1)" + mark(n));
  return m;
}

Mapping parse_root(const YAML::Node& root) {
  Mapping mapping;
  if (!root.IsMap()) fail("(root)", "must be a map with `messages`");
  if (root["sensor_id"]) mapping.sensor_id = as<std::uint32_t>(root["sensor_id"], "sensor_id");
  if (root["mounting"]) mapping.mounting = parse_mounting(root["mounting"], "mounting");
  const auto& msgs = root["messages"];
  if (!msgs || !msgs.IsSequence() || msgs.size() == 0)
    fail("messages", "must be a non-empty list");
  for (std::size_t i = 0; i < msgs.size(); ++i) {
    const auto& mn = msgs[i];
    const std::string w = "messages[" + std::to_string(i) + "]";
    if (!mn.IsMap()) fail(w, "must be a map" + mark(mn));
    MessageMapping mm;
    if (!mn["message"]) fail(w + ".message", "missing (the DBC message name)" + mark(mn));
    mm.message = as<std::string>(mn["message"], w + ".message");
    if (const auto& c = mn["counter"]) {
      CounterMapping cm;
      if (c.IsScalar()) {
        cm.signal = as<std::string>(c, w + ".counter");
      } else if (c.IsMap() && c["signal"]) {
        cm.signal = as<std::string>(c["signal"], w + ".counter.signal");
        if (c["resync_after_rejects"])
          cm.resync_after_rejects = as<std::uint32_t>(c["resync_after_rejects"], w + ".counter.resync_after_rejects");
        if (c["resync_gap_s"]) cm.resync_gap_s = as<double>(c["resync_gap_s"], w + ".counter.resync_gap_s");
      } else {
        fail(w + ".counter", "must be a signal name or {signal: NAME}" + mark(c));
      }
      mm.counter = cm;
    }
    if (const auto& c = mn["crc"]) {
      CrcMapping cm;
      if (!c.IsMap() || !c["signal"]) fail(w + ".crc", "must be {signal: NAME, ...}" + mark(c));
      cm.signal = as<std::string>(c["signal"], w + ".crc.signal");
      if (c["algorithm"]) {
        const auto a = as<std::string>(c["algorithm"], w + ".crc.algorithm");
        if (a != "crc8_sae_j1850")
          fail(w + ".crc.algorithm", "unknown algorithm '" + a + "' (known: crc8_sae_j1850)");
      }
      if (c["data_id"]) {
        const auto id = as<std::uint32_t>(c["data_id"], w + ".crc.data_id");
        if (id > 0xFFFF) fail(w + ".crc.data_id", "must fit in 16 bits");
        cm.data_id = static_cast<std::uint16_t>(id);
      }
      mm.crc = cm;
    }
    const auto& sensors = mn["sensors"];
    if (!sensors || !sensors.IsSequence() || sensors.size() == 0)
      fail(w + ".sensors", "must be a non-empty list" + mark(mn));
    for (std::size_t j = 0; j < sensors.size(); ++j) {
      const auto& sn = sensors[j];
      const std::string ws = w + ".sensors[" + std::to_string(j) + "]";
      if (!sn.IsMap()) fail(ws, "must be a map" + mark(sn));
      SensorMapping sm;
      sm.sensor_id = mapping.sensor_id;
      sm.mounting = mapping.mounting;
      if (!sn["kind"]) fail(ws + ".kind", "missing (mag, accel or gyro)" + mark(sn));
      const auto kind_text = as<std::string>(sn["kind"], ws + ".kind");
      const auto kind = parse_sensor_kind(kind_text);
      if (!kind) fail(ws + ".kind", "unknown kind '" + kind_text + "' (mag, accel or gyro)");
      sm.kind = *kind;
      if (!sn["unit"]) fail(ws + ".unit", "missing" + mark(sn));
      sm.unit = as<std::string>(sn["unit"], ws + ".unit");
      const auto scale = unit_scale_to_si(sm.kind, sm.unit);
      if (!scale) fail(ws + ".unit", "unknown unit '" + sm.unit + "' for " + kind_text);
      sm.scale_to_si = *scale;
      const auto& axes = sn["axes"];
      if (!axes || !axes.IsSequence() || axes.size() != 3)
        fail(ws + ".axes", "must list 3 signal names [x, y, z]" + mark(sn));
      for (std::size_t k = 0; k < 3; ++k) sm.axes[k] = as<std::string>(axes[k], ws + ".axes");
      if (sn["sensor_id"]) sm.sensor_id = as<std::uint32_t>(sn["sensor_id"], ws + ".sensor_id");
      if (sn["mounting"]) sm.mounting = parse_mounting(sn["mounting"], ws + ".mounting");
      mm.sensors.push_back(sm);
    }
    mapping.messages.push_back(std::move(mm));
  }
  return mapping;
}

}  // namespace

MappingLoadResult parse_mapping(std::string_view yaml, const std::string& source) {
  MappingLoadResult result;
  try {
    const YAML::Node root = YAML::Load(std::string(yaml));
    result.mapping = parse_root(root);
  } catch (const MappingError& e) {
    result.error = source + ": " + e.where + ": " + e.what;
  } catch (const YAML::Exception& e) {
    result.error = source + ": YAML error: " + e.what();
  }
  return result;
}

MappingLoadResult load_mapping(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    MappingLoadResult r;
    r.error = path + ": cannot open mapping file";
    return r;
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_mapping(ss.str(), path);
}

}  // namespace ecompass::transport
