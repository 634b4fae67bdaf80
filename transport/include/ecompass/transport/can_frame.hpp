// One CAN frame as the transport layer sees it: classic or FD, 11- or 29-bit id, data, flags, and
// the kernel receive timestamp. Plain value type, independent of <linux/can.h>.
#pragma once

#include <array>
#include <cstdint>

namespace ecompass::transport {

// Largest identifier values.
inline constexpr std::uint32_t kMaxStandardId = 0x7FFu;
inline constexpr std::uint32_t kMaxExtendedId = 0x1FFFFFFFu;
inline constexpr std::size_t kMaxClassicData = 8;
inline constexpr std::size_t kMaxFdData = 64;

// Valid receive stamps (the project's time rule 1, deploy/can/README.md): 0 (1970-01-01) to
// 4,102,444,800 s (2100-01-01T00:00:00Z) inclusive, in ns since the Unix epoch.
inline constexpr std::int64_t kLatestStampSeconds = 4'102'444'800;
inline constexpr std::int64_t kLatestStampNs = kLatestStampSeconds * 1'000'000'000;
constexpr bool is_valid_stamp(std::int64_t stamp_ns) {
  return stamp_ns >= 0 && stamp_ns <= kLatestStampNs;
}

struct CanFrame {
  // Identifier without any flag bits (11 bits when !extended, 29 bits when extended). For an
  // error frame: the error class bits (CAN_ERR_* of <linux/can/error.h>, without CAN_ERR_FLAG).
  std::uint32_t id = 0;
  bool extended = false;  // 29-bit identifier
  bool fd = false;        // CAN FD frame (up to 64 data bytes)
  bool brs = false;       // FD: bit-rate switch
  bool esi = false;       // FD: error state indicator of the transmitter
  bool remote = false;    // classic remote transmission request (no data)
  bool error = false;     // error frame (CAN_ERR_FLAG): id holds the error class, data the details
  std::uint8_t len = 0;   // data length in bytes (0..8 classic; 0..8,12,16,20,24,32,48,64 FD);
                          // for a remote frame: the requested length
  std::array<std::uint8_t, kMaxFdData> data{};
  // Receive time, ns since the Unix epoch: the kernel timestamp (SO_TIMESTAMPNS) for frames from
  // a socket, the recorded time for frames from a log; 0 when unknown.
  std::int64_t stamp_ns = 0;
};

// True when `len` is a length a CAN FD frame can carry (0..8, 12, 16, 20, 24, 32, 48, 64).
constexpr bool is_valid_fd_length(unsigned len) {
  return len <= 8 || len == 12 || len == 16 || len == 20 || len == 24 || len == 32 || len == 48 ||
         len == 64;
}

// Frames compare equal when every field that travels on the bus (and the stamp) is equal; data
// beyond `len` is ignored.
bool operator==(const CanFrame& a, const CanFrame& b);
inline bool operator!=(const CanFrame& a, const CanFrame& b) {
  return !(a == b);
}

}  // namespace ecompass::transport
