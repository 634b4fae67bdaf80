// The mapping from DBC signals to sensor quantities: which message carries which sensor, which
// signals are its x/y/z axes, their unit, the sensor -> body mounting rotation, and the optional
// alive-counter and CRC signals of each message. Read from YAML; format in deploy/can/README.md.
//
// One mapping may describe several sensor modules on one bus (`modules:`, each with its own
// sensor_id, mounting and messages); a mapping with top-level `messages:` is one module. Either
// way the messages end up in one flat list whose sensors carry their module's sensor_id, so
// SampleDecoder serves every module at once; `modules` says which sensor_ids exist and their
// names for DDS.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "ecompass/expected.hpp"

namespace ecompass::transport {

enum class SensorKind : std::uint8_t { kMag = 0, kAccel = 1, kGyro = 2 };
inline constexpr std::size_t kSensorKindCount = 3;
const char* to_string(SensorKind kind);  // "mag", "accel", "gyro"
std::optional<SensorKind> parse_sensor_kind(std::string_view text);

// Factor turning a value in `unit` into the SI unit of `kind` (uT for mag, m/s^2 for accel, rad/s
// for gyro); nullopt for a unit this kind does not know. Units listed in deploy/can/README.md.
// Blanks around the unit are ignored; the micro, squared and degree signs are read in UTF-8 and
// as the single Windows-1252 bytes CANdb++ writes, and micro also as the Greek mu.
std::optional<double> unit_scale_to_si(SensorKind kind, std::string_view unit);

// Where a sensor reports that it saturated (`saturated:` of a sensor): a status signal of the
// same message, saturated when its raw value equals `equals` (a status code, e.g. 1 of the
// classic *_STATUS) or has a bit of `mask` set (a bit field, e.g. the FD IMU_STATUS).
struct SaturationMapping {
  std::string signal;
  std::optional<std::uint32_t> equals;
  std::optional<std::uint32_t> mask;
};

struct SensorMapping {
  SensorKind kind = SensorKind::kMag;
  std::uint32_t sensor_id = 1;      // DDS key; the module's unless overridden
  std::array<std::string, 3> axes;  // signal names of sensor x, y, z
  std::string unit;                 // unit of the DBC physical values
  double scale_to_si = 1.0;         // from unit_scale_to_si(kind, unit)
  Eigen::Matrix3d mounting = Eigen::Matrix3d::Identity();  // body = mounting * sensor
  std::optional<SaturationMapping> saturated;  // the sensor's own saturation report, if any
};

enum class CrcAlgorithm { kCrc8SaeJ1850 };

struct CrcMapping {
  std::string signal;  // 8-bit, byte-aligned signal holding the CRC
  CrcAlgorithm algorithm = CrcAlgorithm::kCrc8SaeJ1850;
  std::optional<std::uint16_t> data_id;  // default: low 16 bits of the CAN id
};

struct CounterMapping {
  std::string signal;                      // unsigned counter signal; modulus 2^length
  std::uint32_t resync_after_rejects = 3;  // see AliveCounterParams
  double resync_gap_s = 0.5;
};

struct MessageMapping {
  std::string message;  // DBC message name
  std::optional<CounterMapping> counter;
  std::optional<CrcMapping> crc;
  std::vector<SensorMapping> sensors;
};

// One sensor module of the bus.
struct MappingModule {
  std::uint32_t sensor_id = 1;  // SensorSample::sensor_id of its samples
  // The DDS sensor_id key its samples are published under (`name:` in the YAML); empty: the
  // reader chooses (its --sensor-id for the first module).
  std::string name;
};

struct Mapping {
  std::uint32_t sensor_id = 1;                             // top-level default (one module)
  Eigen::Matrix3d mounting = Eigen::Matrix3d::Identity();  // top-level default
  std::vector<MessageMapping> messages;                    // every module's, in file order
  // Every sensor_id the messages produce, in order of first appearance (one entry per module; a
  // per-sensor `sensor_id:` override of a one-module mapping adds its own).
  std::vector<MappingModule> modules;

  const MappingModule* find_module(std::uint32_t sensor_id) const;
};

// The mapping, or "<source>: messages[1].sensors[0].unit: unknown unit 'furlong' for accel".
using MappingLoadResult = Expected<Mapping>;

// Parses mapping YAML. Checks the structure (an unknown key is an error naming it), units, that
// mountings are rotations (orthonormal, det +1, to 1e-6), that no signal is used twice in a
// message, that each (sensor_id, kind) stream comes from one sensor, and numbers (finite, in
// range); YAML nested deeper than kMaxMappingDepth is refused before yaml-cpp sees it. Whether
// the signals exist is checked by SampleDecoder::create against a DBC.
inline constexpr int kMaxMappingDepth = 32;
MappingLoadResult parse_mapping(std::string_view yaml, const std::string& source = "<string>");
// Reads and parses a mapping file, bounded as load_dbc (kMaxDescriptionFileBytes).
MappingLoadResult load_mapping(const std::string& path);

// Rotation from roll, pitch, yaw in degrees: Rz(yaw) * Ry(pitch) * Rx(roll).
Eigen::Matrix3d rotation_from_rpy_deg(double roll_deg, double pitch_deg, double yaw_deg);

}  // namespace ecompass::transport
