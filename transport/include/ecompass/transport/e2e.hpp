// End-to-end protection of sensor messages, modelled on AUTOSAR E2E (profile 1-like): an 8-bit
// CRC over a data id and the payload, and an alive counter checked for repeats, stale frames and
// lost frames. Layout and rules: deploy/can/README.md.
#pragma once

#include <cstddef>
#include <cstdint>

namespace ecompass::transport {

// CRC-8/SAE-J1850: poly 0x1D, init 0xFF, no reflection, final xor 0xFF; check("123456789") 0x4B
// (parameters as AUTOSAR SWS CRC Library, Crc_CalculateCRC8, and the Rocksoft catalogue).
std::uint8_t crc8_sae_j1850(const std::uint8_t* data, std::size_t size);

// The E2E CRC of a message: CRC-8/SAE-J1850 over data_id low byte, data_id high byte, then
// payload[0..size) except payload[crc_byte].
std::uint8_t compute_e2e_crc(std::uint16_t data_id, const std::uint8_t* payload, std::size_t size,
                             std::size_t crc_byte);

struct AliveCounterParams {
  // Counter modulus, 2^bits of the counter signal (16 for 4 bits). Must be >= 2.
  std::uint32_t modulus = 16;
  // Consecutive rejected frames after which the checker accepts the next one and resynchronises
  // (a restarted sender is not locked out). 0: never.
  std::uint32_t resync_after_rejects = 3;
  // A gap since the last accepted frame longer than this (ns, by frame stamps) resynchronises:
  // the counter may have wrapped any number of times. 0: never.
  std::int64_t resync_gap_ns = 500'000'000;
};

enum class CounterVerdict {
  kInitial,     // first frame (or resynchronised): accepted
  kOk,          // counter advanced by 1
  kFramesLost,  // advanced by 2..modulus/2: accepted, `lost` frames missing before it
  kRepeated,    // same counter as the last accepted frame: rejected
  kStale,       // behind the last accepted frame: rejected
};

struct CounterCheck {
  CounterVerdict verdict = CounterVerdict::kInitial;
  std::uint32_t lost = 0;  // frames missing (kFramesLost only)
  bool accepted() const {
    return verdict != CounterVerdict::kRepeated && verdict != CounterVerdict::kStale;
  }
};

// Alive-counter state machine of one message.
class AliveCounterChecker {
 public:
  AliveCounterChecker() = default;
  explicit AliveCounterChecker(const AliveCounterParams& params) : params_(params) {}
  const AliveCounterParams& params() const { return params_; }

  CounterCheck check(std::uint64_t counter, std::int64_t stamp_ns);
  void reset();

 private:
  AliveCounterParams params_;
  bool has_last_ = false;
  std::uint32_t last_ = 0;
  std::int64_t last_stamp_ns_ = 0;
  std::uint32_t rejects_in_row_ = 0;
};

}  // namespace ecompass::transport
