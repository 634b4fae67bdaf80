#include "ecompass/transport/mapping.hpp"

#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <initializer_list>
#include <sstream>
#include <stdexcept>

#include "ecompass/printable.hpp"
#include "ecompass/regular_file.hpp"
#include "ecompass/transport/dbc.hpp"

namespace ecompass::transport {

const char* to_string(SensorKind kind) {
  switch (kind) {
    case SensorKind::kMag:
      return "mag";
    case SensorKind::kAccel:
      return "accel";
    case SensorKind::kGyro:
      return "gyro";
  }
  return "?";
}

std::optional<SensorKind> parse_sensor_kind(std::string_view t) {
  if (t == "mag" || t == "magnetometer") return SensorKind::kMag;
  if (t == "accel" || t == "accelerometer" || t == "acc") return SensorKind::kAccel;
  if (t == "gyro" || t == "gyroscope" || t == "gyr") return SensorKind::kGyro;
  return std::nullopt;
}

namespace {

// The spelling of a unit compared: blanks around it dropped, and the three signs units use
// outside ASCII in their UTF-8 form, whichever way the file wrote them. CANdb++ writes DBC files
// in Windows-1252, where the micro, squared and degree signs are single bytes (0xB5, 0xB2, 0xB0);
// and micro is also typed as the Greek letter mu (U+03BC). Unnormalised, such a unit was
// "unknown", not compared, and a mapping 1000 times off passed without a word.
std::string canonical_unit(std::string_view u) {
  while (!u.empty() && (u.front() == ' ' || u.front() == '\t')) u.remove_prefix(1);
  while (!u.empty() && (u.back() == ' ' || u.back() == '\t')) u.remove_suffix(1);
  std::string out;
  for (std::size_t i = 0; i < u.size(); ++i) {
    const auto c = static_cast<unsigned char>(u[i]);
    const auto next = i + 1 < u.size() ? static_cast<unsigned char>(u[i + 1]) : 0u;
    if ((c == 0xC2 && (next == 0xB5 || next == 0xB2 || next == 0xB0)) ||
        (c == 0xCE && next == 0xBC)) {
      out += c == 0xCE ? "\xC2\xB5" : std::string{u[i], u[i + 1]};  // Greek mu -> micro sign
      ++i;
    } else if (c == 0xB5 || c == 0xB2 || c == 0xB0) {
      out += '\xC2';  // a lone Windows-1252 / Latin-1 byte: the same sign in UTF-8
      out += static_cast<char>(c);
    } else {
      out += u[i];
    }
  }
  return out;
}

}  // namespace

std::optional<double> unit_scale_to_si(SensorKind kind, std::string_view unit) {
  const std::string u = canonical_unit(unit);
  constexpr double kStandardGravity = 9.80665;  // m/s^2 per g (CGPM 1901)
  constexpr double kPi = 3.14159265358979323846;
  switch (kind) {
    case SensorKind::kMag:
      if (u == "uT" || u == "µT" || u == "microtesla") return 1.0;
      if (u == "nT") return 1e-3;
      if (u == "mT") return 1e3;
      if (u == "T") return 1e6;
      if (u == "G" || u == "gauss" || u == "Gs") return 100.0;  // 1 G = 1e-4 T
      if (u == "mG" || u == "mGs") return 0.1;                  // milligauss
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

const MappingModule* Mapping::find_module(std::uint32_t id) const {
  for (const auto& m : modules)
    if (m.sensor_id == id) return &m;
  return nullptr;
}

namespace {

// Longest accepted counter resync gap: the gap is converted to int64 ns, and an hour is far
// beyond any sensor period.
constexpr double kMaxResyncGapS = 3600.0;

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

// An unknown key is an error naming it: a typo such as `scale:` must not be ignored. So is a key
// given twice: yaml-cpp keeps both and reads the first, so the second would be ignored unseen.
void check_keys(const YAML::Node& n, std::initializer_list<const char*> known,
                const std::string& where) {
  std::vector<std::string> seen;
  for (auto it = n.begin(); it != n.end(); ++it) {
    const std::string key = it->first.IsScalar() ? it->first.Scalar() : std::string("(not a name)");
    if (std::find(seen.begin(), seen.end(), key) != seen.end())
      fail(where.empty() ? key : where + "." + key, "given twice" + mark(it->first));
    seen.push_back(key);
    bool ok = false;
    std::string list;
    for (const char* k : known) {
      ok = ok || key == k;
      list += (list.empty() ? "" : ", ") + std::string(k);
    }
    if (!ok)
      fail(where.empty() ? key : where + "." + key,
           "unknown key (known here: " + list + ")" + mark(it->first));
  }
}

double finite_number(const YAML::Node& n, const std::string& where) {
  const auto v = as<double>(n, where);
  if (!std::isfinite(v)) fail(where, "must be a finite number" + mark(n));
  return v;
}

std::uint32_t unsigned_number(const YAML::Node& n, const std::string& where) {
  // yaml-cpp reads "-1" as 4294967295 for an unsigned type.
  if (n.IsScalar() && !n.Scalar().empty() && n.Scalar()[0] == '-')
    fail(where, "must not be negative" + mark(n));
  return as<std::uint32_t>(n, where);
}

Eigen::Matrix3d parse_mounting(const YAML::Node& n, const std::string& where) {
  if (!n.IsMap()) fail(where, "must be a map with `matrix` or `rpy_deg`" + mark(n));
  check_keys(n, {"matrix", "rpy_deg"}, where);
  if (n["matrix"] && n["rpy_deg"]) fail(where, "give `matrix` or `rpy_deg`, not both" + mark(n));
  Eigen::Matrix3d m;
  if (n["matrix"]) {
    const auto& rows = n["matrix"];
    if (!rows.IsSequence() || rows.size() != 3)
      fail(where + ".matrix", "must be 3 rows" + mark(rows));
    for (int r = 0; r < 3; ++r) {
      const auto& row = rows[static_cast<std::size_t>(r)];
      if (!row.IsSequence() || row.size() != 3)
        fail(where + ".matrix", "row " + std::to_string(r) + " must have 3 numbers" + mark(row));
      for (int c = 0; c < 3; ++c)
        m(r, c) = as<double>(row[static_cast<std::size_t>(c)], where + ".matrix");
    }
  } else if (n["rpy_deg"]) {
    const auto& v = n["rpy_deg"];
    if (!v.IsSequence() || v.size() != 3)
      fail(where + ".rpy_deg", "must be [roll, pitch, yaw]" + mark(v));
    // Within a turn either way: a larger angle is a typo, and at 1e300 deg the rotation's
    // arithmetic has no digits left (it would come out as some arbitrary rotation).
    auto angle = [&](std::size_t k) {
      const double a = finite_number(v[k], where + ".rpy_deg");
      if (std::abs(a) > 360.0)
        fail(where + ".rpy_deg", "angles must be within +-360 deg" + mark(v[k]));
      return a;
    };
    m = rotation_from_rpy_deg(angle(0), angle(1), angle(2));
  } else {
    fail(where, "needs `matrix` or `rpy_deg`" + mark(n));
  }
  if (!m.allFinite() ||
      (m * m.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6 ||
      std::abs(m.determinant() - 1.0) > 1e-6)
    fail(where, "is not a rotation (orthonormal with determinant +1)" + mark(n));
  return m;
}

CounterMapping parse_counter(const YAML::Node& c, const std::string& w) {
  CounterMapping cm;
  if (c.IsScalar()) {
    cm.signal = as<std::string>(c, w);
    return cm;
  }
  if (!c.IsMap() || !c["signal"]) fail(w, "must be a signal name or {signal: NAME}" + mark(c));
  check_keys(c, {"signal", "resync_after_rejects", "resync_gap_s"}, w);
  cm.signal = as<std::string>(c["signal"], w + ".signal");
  if (c["resync_after_rejects"])
    cm.resync_after_rejects =
        unsigned_number(c["resync_after_rejects"], w + ".resync_after_rejects");
  if (c["resync_gap_s"]) {
    cm.resync_gap_s = finite_number(c["resync_gap_s"], w + ".resync_gap_s");
    if (cm.resync_gap_s < 0 || cm.resync_gap_s > kMaxResyncGapS)
      fail(w + ".resync_gap_s", "must be 0 (never) to " +
                                    std::to_string(static_cast<int>(kMaxResyncGapS)) + " s" +
                                    mark(c["resync_gap_s"]));
  }
  return cm;
}

CrcMapping parse_crc(const YAML::Node& c, const std::string& w) {
  CrcMapping cm;
  if (!c.IsMap() || !c["signal"]) fail(w, "must be {signal: NAME, ...}" + mark(c));
  check_keys(c, {"signal", "algorithm", "data_id"}, w);
  cm.signal = as<std::string>(c["signal"], w + ".signal");
  if (c["algorithm"]) {
    const auto a = as<std::string>(c["algorithm"], w + ".algorithm");
    if (a != "crc8_sae_j1850")
      fail(w + ".algorithm", "unknown algorithm '" + a + "' (known: crc8_sae_j1850)");
  }
  if (c["data_id"]) {
    const auto id = unsigned_number(c["data_id"], w + ".data_id");
    if (id > 0xFFFF) fail(w + ".data_id", "must fit in 16 bits");
    cm.data_id = static_cast<std::uint16_t>(id);
  }
  return cm;
}

SaturationMapping parse_saturation(const YAML::Node& n, const std::string& w) {
  if (!n.IsMap() || !n["signal"] || (!n["equals"] == !n["mask"]))
    fail(w, "must be {signal: NAME, equals: VALUE} or {signal: NAME, mask: BITS}" + mark(n));
  check_keys(n, {"signal", "equals", "mask"}, w);
  SaturationMapping sm;
  sm.signal = as<std::string>(n["signal"], w + ".signal");
  if (n["equals"]) sm.equals = unsigned_number(n["equals"], w + ".equals");
  if (n["mask"]) {
    sm.mask = unsigned_number(n["mask"], w + ".mask");
    if (*sm.mask == 0) fail(w + ".mask", "must have a bit set" + mark(n["mask"]));
  }
  return sm;
}

SensorMapping parse_sensor(const YAML::Node& sn, const std::string& ws, std::uint32_t sensor_id,
                           const Eigen::Matrix3d& mounting) {
  if (!sn.IsMap()) fail(ws, "must be a map" + mark(sn));
  check_keys(sn, {"kind", "unit", "axes", "sensor_id", "mounting", "saturated"}, ws);
  SensorMapping sm;
  sm.sensor_id = sensor_id;
  sm.mounting = mounting;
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
  if (sn["sensor_id"]) sm.sensor_id = unsigned_number(sn["sensor_id"], ws + ".sensor_id");
  if (sn["mounting"]) sm.mounting = parse_mounting(sn["mounting"], ws + ".mounting");
  if (sn["saturated"]) sm.saturated = parse_saturation(sn["saturated"], ws + ".saturated");
  return sm;
}

MessageMapping parse_message(const YAML::Node& mn, const std::string& w, std::uint32_t sensor_id,
                             const Eigen::Matrix3d& mounting) {
  if (!mn.IsMap()) fail(w, "must be a map" + mark(mn));
  check_keys(mn, {"message", "counter", "crc", "sensors"}, w);
  MessageMapping mm;
  if (!mn["message"]) fail(w + ".message", "missing (the DBC message name)" + mark(mn));
  mm.message = as<std::string>(mn["message"], w + ".message");
  if (const auto& c = mn["counter"]) mm.counter = parse_counter(c, w + ".counter");
  if (const auto& c = mn["crc"]) mm.crc = parse_crc(c, w + ".crc");
  const auto& sensors = mn["sensors"];
  if (!sensors || !sensors.IsSequence() || sensors.size() == 0)
    fail(w + ".sensors", "must be a non-empty list" + mark(mn));
  std::vector<std::string> axes_used;
  for (std::size_t j = 0; j < sensors.size(); ++j) {
    const std::string ws = w + ".sensors[" + std::to_string(j) + "]";
    mm.sensors.push_back(parse_sensor(sensors[j], ws, sensor_id, mounting));
    for (const auto& a : mm.sensors.back().axes) {
      if (std::find(axes_used.begin(), axes_used.end(), a) != axes_used.end())
        fail(ws + ".axes",
             "signal " + a + " is used twice in this message" + mark(sensors[j]["axes"]));
      axes_used.push_back(a);
    }
  }
  return mm;
}

void parse_messages(const YAML::Node& msgs, const std::string& where, std::uint32_t sensor_id,
                    const Eigen::Matrix3d& mounting, std::vector<MessageMapping>& out) {
  if (!msgs || !msgs.IsSequence() || msgs.size() == 0) fail(where, "must be a non-empty list");
  for (std::size_t i = 0; i < msgs.size(); ++i)
    out.push_back(
        parse_message(msgs[i], where + "[" + std::to_string(i) + "]", sensor_id, mounting));
}

// modules: [{sensor_id: N, name: S, mounting: ..., messages: [...]}, ...]
void parse_modules(const YAML::Node& mods, Mapping& mapping, std::vector<std::string>& names) {
  if (!mods.IsSequence() || mods.size() == 0)
    fail("modules", "must be a non-empty list" + mark(mods));
  for (std::size_t k = 0; k < mods.size(); ++k) {
    const auto& mod = mods[k];
    const std::string w = "modules[" + std::to_string(k) + "]";
    if (!mod.IsMap()) fail(w, "must be a map" + mark(mod));
    check_keys(mod, {"sensor_id", "name", "mounting", "messages"}, w);
    if (!mod["sensor_id"])
      fail(w + ".sensor_id", "missing (each module needs its own)" + mark(mod));
    const std::uint32_t id = unsigned_number(mod["sensor_id"], w + ".sensor_id");
    const std::string name =
        mod["name"] ? as<std::string>(mod["name"], w + ".name") : std::string();
    if (mod["name"] && name.empty()) fail(w + ".name", "must not be empty" + mark(mod["name"]));
    for (std::size_t j = 0; j < mapping.modules.size(); ++j) {
      if (mapping.modules[j].sensor_id == id)
        fail(w + ".sensor_id",
             std::to_string(id) + " is also modules[" + std::to_string(j) + "]'s" + mark(mod));
      if (!name.empty() && mapping.modules[j].name == name)
        fail(w + ".name",
             "'" + name + "' is also modules[" + std::to_string(j) + "]'s" + mark(mod));
    }
    mapping.modules.push_back({id, name});
    names.push_back(name);
    const Eigen::Matrix3d mounting =
        mod["mounting"] ? parse_mounting(mod["mounting"], w + ".mounting") : mapping.mounting;
    parse_messages(mod["messages"], w + ".messages", id, mounting, mapping.messages);
  }
}

// Every (sensor_id, kind) is one stream: two sensors feeding it would interleave two devices.
void check_streams(const Mapping& mapping) {
  std::vector<std::pair<std::uint32_t, SensorKind>> seen;
  for (const auto& mm : mapping.messages)
    for (const auto& sm : mm.sensors) {
      const std::pair<std::uint32_t, SensorKind> key{sm.sensor_id, sm.kind};
      if (std::find(seen.begin(), seen.end(), key) != seen.end())
        fail("messages", "sensor_id " + std::to_string(sm.sensor_id) + " has two " +
                             to_string(sm.kind) + " sensors (the second in message " + mm.message +
                             ")");
      seen.push_back(key);
    }
}

Mapping parse_root(const YAML::Node& root) {
  Mapping mapping;
  if (!root.IsMap()) fail("(root)", "must be a map with `messages` or `modules`");
  check_keys(root, {"sensor_id", "mounting", "messages", "modules"}, "");
  if (root["sensor_id"]) mapping.sensor_id = unsigned_number(root["sensor_id"], "sensor_id");
  if (root["mounting"]) mapping.mounting = parse_mounting(root["mounting"], "mounting");
  std::vector<std::string> names;
  if (root["modules"]) {
    if (root["messages"] || root["sensor_id"])
      fail("modules",
           "give `modules` (several modules) or top-level `sensor_id`/`messages` (one), not both");
    parse_modules(root["modules"], mapping, names);
  } else {
    parse_messages(root["messages"], "messages", mapping.sensor_id, mapping.mounting,
                   mapping.messages);
    mapping.modules.push_back({mapping.sensor_id, {}});
  }
  // Per-sensor sensor_id overrides of a one-module mapping: each id is a module of its own.
  for (const auto& mm : mapping.messages)
    for (const auto& sm : mm.sensors)
      if (!mapping.find_module(sm.sensor_id)) mapping.modules.push_back({sm.sensor_id, {}});
  check_streams(mapping);
  return mapping;
}

// Nesting depth of YAML text, counted before yaml-cpp parses it (its recursion on a deeply nested
// document ends in an unhelpful error): block indentation levels plus flow brackets. Returns the
// 1-based line where `limit` is first exceeded, 0 if never.
int line_exceeding_depth(std::string_view text, int limit) {
  std::vector<std::size_t> indents;
  int flow = 0, line = 1;
  bool at_line_start = true, in_single = false, in_double = false, comment = false;
  std::size_t indent = 0;
  for (char ch : text) {
    if (ch == '\n') {
      ++line;
      at_line_start = true;
      indent = 0;
      comment = false;
      continue;
    }
    if (comment) continue;
    if (at_line_start) {
      if (ch == ' ' || ch == '-') {  // a "- " item nests one level deeper than its key
        ++indent;
        continue;
      }
      at_line_start = false;
      if (ch != '#' && flow == 0) {
        while (!indents.empty() && indents.back() >= indent) indents.pop_back();
        indents.push_back(indent);
      }
    }
    if (in_double) {
      in_double = ch != '"';
      continue;
    }
    if (in_single) {
      in_single = ch != '\'';
      continue;
    }
    if (ch == '#') comment = true;
    if (ch == '"') in_double = true;
    if (ch == '\'') in_single = true;
    if (ch == '[' || ch == '{') ++flow;
    if ((ch == ']' || ch == '}') && flow > 0) --flow;
    if (static_cast<int>(indents.size()) + flow > limit) return line;
  }
  return 0;
}

}  // namespace

MappingLoadResult parse_mapping(std::string_view yaml, const std::string& source) {
  try {
    if (const int line = line_exceeding_depth(yaml, kMaxMappingDepth))
      fail("(document)", "nested deeper than " + std::to_string(kMaxMappingDepth) +
                             " levels at line " + std::to_string(line) +
                             " (a mapping needs about 8)");
    const YAML::Node root = YAML::Load(std::string(yaml));
    return parse_root(root);
  } catch (const MappingError& e) {
    return Unexpected(printable(source + ": " + e.where + ": " + e.what));
  } catch (const YAML::Exception& e) {
    return Unexpected(source + ": YAML error: " + e.what());
  }
}

MappingLoadResult load_mapping(const std::string& path) {
  // Bounded, as the DBC (load_dbc).
  const auto text = read_regular_file(path, kMaxDescriptionFileBytes);
  if (!text) return Unexpected("mapping file " + text.error());
  return parse_mapping(*text, path);
}

}  // namespace ecompass::transport
