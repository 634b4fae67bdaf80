#include "ecompass/transport/e2e.hpp"

#include <array>

namespace ecompass::transport {
namespace {

// Table for poly 0x1D, MSB first.
constexpr std::array<std::uint8_t, 256> make_table() {
  std::array<std::uint8_t, 256> t{};
  for (unsigned i = 0; i < 256; ++i) {
    unsigned c = i;
    for (int b = 0; b < 8; ++b) c = (c & 0x80u) ? ((c << 1) ^ 0x1Du) : (c << 1);
    t[i] = static_cast<std::uint8_t>(c & 0xFFu);
  }
  return t;
}
constexpr std::array<std::uint8_t, 256> kTable = make_table();

inline std::uint8_t step(std::uint8_t crc, std::uint8_t byte) {
  return kTable[crc ^ byte];
}

}  // namespace

std::uint8_t crc8_sae_j1850(const std::uint8_t* data, std::size_t size) {
  std::uint8_t crc = 0xFF;
  for (std::size_t i = 0; i < size; ++i) crc = step(crc, data[i]);
  return static_cast<std::uint8_t>(crc ^ 0xFFu);
}

std::uint8_t compute_e2e_crc(std::uint16_t data_id, const std::uint8_t* payload, std::size_t size,
                             std::size_t crc_byte) {
  std::uint8_t crc = 0xFF;
  crc = step(crc, static_cast<std::uint8_t>(data_id & 0xFFu));
  crc = step(crc, static_cast<std::uint8_t>(data_id >> 8));
  for (std::size_t i = 0; i < size; ++i)
    if (i != crc_byte) crc = step(crc, payload[i]);
  return static_cast<std::uint8_t>(crc ^ 0xFFu);
}

CounterCheck AliveCounterChecker::check(std::uint64_t counter, std::int64_t stamp_ns) {
  const std::uint32_t m = params_.modulus < 2 ? 2 : params_.modulus;
  const auto c = static_cast<std::uint32_t>(counter % m);
  CounterCheck result;
  const bool gap = has_last_ && params_.resync_gap_ns > 0 &&
                   (stamp_ns - last_stamp_ns_ > params_.resync_gap_ns ||
                    stamp_ns < last_stamp_ns_ - params_.resync_gap_ns);
  const bool resync =
      params_.resync_after_rejects > 0 && rejects_in_row_ >= params_.resync_after_rejects;
  if (!has_last_ || gap || resync) {
    result.verdict = CounterVerdict::kInitial;
  } else {
    const std::uint32_t delta = (c + m - last_) % m;
    if (delta == 0) {
      result.verdict = CounterVerdict::kRepeated;
    } else if (delta > m / 2) {
      result.verdict = CounterVerdict::kStale;
    } else if (delta == 1) {
      result.verdict = CounterVerdict::kOk;
    } else {
      result.verdict = CounterVerdict::kFramesLost;
      result.lost = delta - 1;
    }
  }
  if (result.accepted()) {
    has_last_ = true;
    last_ = c;
    last_stamp_ns_ = stamp_ns;
    rejects_in_row_ = 0;
  } else {
    ++rejects_in_row_;
  }
  return result;
}

void AliveCounterChecker::reset() {
  has_last_ = false;
  last_ = 0;
  last_stamp_ns_ = 0;
  rejects_in_row_ = 0;
}

}  // namespace ecompass::transport
