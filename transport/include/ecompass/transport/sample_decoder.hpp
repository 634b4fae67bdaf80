// CAN frame -> decoded sensor samples, driven by a DBC and a mapping (no frame layout in code).
// Checks per frame: known id, DLC at least the DBC size (else rejected), CRC and alive counter
// (E2E, else rejected), DBC min/max (flagged, not rejected), finite values (a sample with a NaN
// or infinite axis is refused and counted). Everything counted, nothing fatal.
//
//   auto dbc = load_dbc("deploy/can/ecompass_module_classic.dbc");
//   auto map = load_mapping("deploy/can/ecompass_module_classic.yaml");
//   auto created = SampleDecoder::create(*dbc, *map);   // error in .error
//   std::vector<SensorSample> samples;
//   created->decode(frame, samples);   // appends 0..n samples
//   DecoderCounters c = created->counters();
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "ecompass/transport/can_frame.hpp"
#include "ecompass/transport/dbc.hpp"
#include "ecompass/transport/e2e.hpp"
#include "ecompass/transport/mapping.hpp"

namespace ecompass::transport {

// Bits of SensorSample::flags.
enum SampleFlags : std::uint32_t {
  kSampleOutOfRange = 1u << 0,  // an axis was outside its DBC [min|max] (value still decoded)
  kSampleFramesLost = 1u << 1,  // the alive counter jumped: frames were lost before this one
  kSampleResynced = 1u << 2,    // first frame of the message, or the counter resynchronised
  kSampleUnchecked = 1u << 3,   // the message has neither counter nor CRC in the mapping
  kSampleSaturated = 1u << 4,   // the sensor's status signal says it saturated (`saturated:`)
};

struct SensorSample {
  SensorKind kind = SensorKind::kMag;
  std::uint32_t sensor_id = 1;
  Eigen::Vector3d value = Eigen::Vector3d::Zero();  // body frame FRD; uT, m/s^2, rad/s
  std::int64_t stamp_ns = 0;                        // the frame's stamp (kernel receive time)
  std::uint32_t flags = 0;                          // SampleFlags
  std::uint32_t frame_id = 0;                       // CAN id of the source frame (no flags)
  std::uint32_t sequence = 0;  // per (message, sensor) count of samples, from 0
};

struct DecoderCounters {
  std::uint64_t frames = 0;            // frames given to decode()
  std::uint64_t frames_decoded = 0;    // frames that produced samples
  std::uint64_t samples = 0;           // samples produced
  std::uint64_t unknown_id = 0;        // id not in the mapping (ignored)
  std::uint64_t non_data = 0;          // remote or error frames (ignored)
  std::uint64_t dlc_too_short = 0;     // len < DBC size: rejected
  std::uint64_t crc_errors = 0;        // CRC mismatch: rejected
  std::uint64_t counter_repeated = 0;  // alive counter repeated: rejected
  std::uint64_t counter_stale = 0;     // alive counter behind: rejected
  std::uint64_t counter_resyncs = 0;   // resynchronisations after the first frame
  std::uint64_t frames_lost = 0;       // frames missing according to counter jumps
  std::uint64_t out_of_range = 0;      // samples flagged kSampleOutOfRange
  std::uint64_t saturated = 0;         // samples flagged kSampleSaturated
  // Samples refused because an axis was NaN or +-inf (a float signal, or a value overflowing in
  // the unit conversion): the mounting rotation mixes the axes, so the whole sample is refused,
  // never passed on with blanks. Its sequence number is used up, so the gap shows downstream.
  std::uint64_t non_finite = 0;
  std::uint64_t frames_non_finite = 0;  // frames whose every sample was refused so
  std::uint64_t rejected() const {
    return dlc_too_short + crc_errors + counter_repeated + counter_stale;
  }
};

enum class FrameVerdict {
  kDecoded,
  kUnknownId,
  kNonData,
  kDlcTooShort,
  kCrcError,
  kCounterRepeated,
  kCounterStale,
  kNonFinite,  // passed the checks, but every sample of it had a non-finite axis (non_finite)
};
const char* to_string(FrameVerdict verdict);
// A frame of a mapped message that failed its checks: untrusted, its stamp included.
inline bool refused(FrameVerdict v) {
  return v != FrameVerdict::kDecoded && v != FrameVerdict::kUnknownId &&
         v != FrameVerdict::kNonData;
}

namespace detail {
struct CompiledMessage;
}
class SampleDecoder;
class SampleEncoder;
// The decoder, or the error naming the message/signal of the mapping that does not fit the DBC.
using SampleDecoderCreateResult = Expected<SampleDecoder>;
using SampleEncoderCreateResult = Expected<SampleEncoder>;

class SampleDecoder {
 public:
  using CreateResult = SampleDecoderCreateResult;
  // Checks the mapping against the DBC (messages and signals exist, CRC signal 8-bit byte
  // aligned, counter unsigned, multiplexed signals not used) and compiles decode plans.
  static CreateResult create(const DbcDatabase& dbc, const Mapping& mapping);

  SampleDecoder(SampleDecoder&&) noexcept;
  SampleDecoder& operator=(SampleDecoder&&) noexcept;
  SampleDecoder(const SampleDecoder&);
  SampleDecoder& operator=(const SampleDecoder&);
  ~SampleDecoder();

  // Decodes one frame, appending its samples to `out` (not cleared).
  FrameVerdict decode(const CanFrame& frame, std::vector<SensorSample>& out);
  // Whether `frame` is a data frame of an id the mapping decodes (decode() would not count it
  // unknown_id or non_data).
  bool maps(const CanFrame& frame) const;
  DecoderCounters counters() const { return counters_; }
  // Clears counters and E2E state (e.g. after a reconnection).
  void reset();

 private:
  SampleDecoder() = default;
  std::optional<std::uint32_t> message_index(const CanFrame& frame) const;  // into messages_
  // decode()'s stages: the E2E checks (a verdict if they refuse the frame, else the flags every
  // sample of it carries), then the sensors' samples (false if every one was non-finite).
  std::optional<FrameVerdict> check_integrity(detail::CompiledMessage& m, const CanFrame& frame,
                                              std::uint32_t& common_flags);
  bool decode_sensors(detail::CompiledMessage& m, const CanFrame& frame, std::uint32_t common_flags,
                      std::vector<SensorSample>& out);
  std::vector<detail::CompiledMessage> messages_;
  // Lookup: key = id | (extended << 31) -> index into messages_; sorted for binary search.
  std::vector<std::pair<std::uint32_t, std::uint32_t>> index_;
  DecoderCounters counters_;
};

// The inverse, for the simulator and the tests: body-frame SI values -> complete frames of a
// mapped message, alive counter incremented per message and CRC filled in. Values are rotated
// into the sensor frame (mounting^T), converted to the DBC unit and quantised by the DBC factor.
struct BodyValues {
  std::optional<Eigen::Vector3d> mag;    // uT
  std::optional<Eigen::Vector3d> accel;  // m/s^2
  std::optional<Eigen::Vector3d> gyro;   // rad/s
  // Per SensorKind: the sensor reports saturation, in the status signal its mapping names
  // (`saturated:`; nothing is sent where it names none). A value beyond its signal's DBC range
  // (sent at the range's end or the field's limit) or not finite sets it too, as a sensor at
  // the end of its range reports it.
  std::array<bool, kSensorKindCount> saturated{};
};

class SampleEncoder {
 public:
  using CreateResult = SampleEncoderCreateResult;
  static CreateResult create(const DbcDatabase& dbc, const Mapping& mapping);

  SampleEncoder(SampleEncoder&&) noexcept;
  SampleEncoder& operator=(SampleEncoder&&) noexcept;
  ~SampleEncoder();

  // Names of the mapped messages in mapping order, and which sensors each carries.
  std::vector<std::string> message_names() const;
  std::vector<SensorKind> sensors_of(std::string_view message) const;
  // Builds the next frame of `message` stamped `stamp_ns`. A sensor of the message missing from
  // `values` is encoded as raw 0. Throws std::invalid_argument for an unknown message name.
  CanFrame encode(std::string_view message, const BodyValues& values, std::int64_t stamp_ns);
  // Sets the next counter value of `message` (tests of repeats and jumps).
  void set_next_counter(std::string_view message, std::uint64_t counter);
  // Axis values encoded so far that lay outside their DBC signal's physical range (or were not
  // finite): sent saturated at the limit, as a sensor at the end of its range reads.
  std::uint64_t values_out_of_range() const;

 private:
  SampleEncoder() = default;
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace ecompass::transport
