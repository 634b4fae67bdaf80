// The mapping from DBC signals to sensor quantities: which message carries which sensor, which
// signals are its x/y/z axes, their unit, the sensor -> body mounting rotation, and the optional
// alive-counter and CRC signals of each message. Read from YAML; format in deploy/can/README.md.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace ecompass::transport {

enum class SensorKind : std::uint8_t { kMag = 0, kAccel = 1, kGyro = 2 };
inline constexpr std::size_t kSensorKindCount = 3;
const char* to_string(SensorKind kind);  // "mag", "accel", "gyro"
std::optional<SensorKind> parse_sensor_kind(std::string_view text);

// Factor turning a value in `unit` into the SI unit of `kind` (uT for mag, m/s^2 for accel, rad/s
// for gyro); nullopt for a unit this kind does not know. Units listed in deploy/can/README.md.
std::optional<double> unit_scale_to_si(SensorKind kind, std::string_view unit);

struct SensorMapping {
  SensorKind kind = SensorKind::kMag;
  std::uint32_t sensor_id = 1;           // DDS key; the module's unless overridden
  std::array<std::string, 3> axes;       // signal names of sensor x, y, z
  std::string unit;                      // unit of the DBC physical values
  double scale_to_si = 1.0;              // from unit_scale_to_si(kind, unit)
  Eigen::Matrix3d mounting = Eigen::Matrix3d::Identity();  // body = mounting * sensor
};

enum class CrcAlgorithm { kCrc8SaeJ1850 };

struct CrcMapping {
  std::string signal;  // 8-bit, byte-aligned signal holding the CRC
  CrcAlgorithm algorithm = CrcAlgorithm::kCrc8SaeJ1850;
  std::optional<std::uint16_t> data_id;  // default: low 16 bits of the CAN id
};

struct CounterMapping {
  std::string signal;                     // unsigned counter signal; modulus 2^length
  std::uint32_t resync_after_rejects = 3; // see AliveCounterParams
  double resync_gap_s = 0.5;
};

struct MessageMapping {
  std::string message;  // DBC message name
  std::optional<CounterMapping> counter;
  std::optional<CrcMapping> crc;
  std::vector<SensorMapping> sensors;
};

struct Mapping {
  std::uint32_t sensor_id = 1;
  Eigen::Matrix3d mounting = Eigen::Matrix3d::Identity();  // module default
  std::vector<MessageMapping> messages;
};

struct MappingLoadResult {
  std::optional<Mapping> mapping;
  std::string error;  // "<source>: messages[1].sensors[0].unit: unknown unit 'furlong' for accel"
};

// Parses mapping YAML. Checks the structure, units and that mountings are rotations
// (orthonormal, det +1, to 1e-6); whether the signals exist is checked by SampleDecoder::create
// against a DBC.
MappingLoadResult parse_mapping(std::string_view yaml, const std::string& source = "<string>");
MappingLoadResult load_mapping(const std::string& path);

// Rotation from roll, pitch, yaw in degrees: Rz(yaw) * Ry(pitch) * Rx(roll).
Eigen::Matrix3d rotation_from_rpy_deg(double roll_deg, double pitch_deg, double yaw_deg);

}  // namespace ecompass::transport
