// SocketCAN (CAN_RAW) receiver and sender, split as ros2_socketcan does (thin syscall layer, RAII
// sockets on top) with what it leaves out: CAN FD, kernel filters in candump syntax, kernel
// receive timestamps (SO_TIMESTAMPNS), error frames -> bus-state events, batched reads
// (recvmmsg), kernel drop counts (SO_RXQ_OVFL), timeouts that tell an idle bus from a failure,
// and reconnection when the interface goes down and comes back.
//
// Every ioctl and setsockopt is checked; a descriptor is owned by a FileDescriptor from the
// moment it exists, so every error path closes it. Linux only (needs AF_CAN in the kernel; on a
// kernel without CAN, open() fails with "Address family not supported").
//
//   ReceiverOptions o;  o.interface = "can0";  o.filters = *parse_can_filters("110:7F0");
//   auto rx = SocketCanReceiver::open(o);          // or rx.error() on failure
//   std::vector<CanFrame> frames;  std::vector<BusEvent> events;
//   ReceiveResult r = rx->receive(frames, events, std::chrono::milliseconds(100));
//   // r.status: kOk (frames and/or events appended), kTimeout (idle bus),
//   //           kInterfaceDown (still down at the deadline; retried on the next call), kError
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "ecompass/expected.hpp"
#include "ecompass/transport/bus_state.hpp"
#include "ecompass/transport/can_filter.hpp"
#include "ecompass/transport/can_frame.hpp"

namespace ecompass::transport {

// Owns a file descriptor; closes it on destruction. Movable, not copyable.
class FileDescriptor {
 public:
  FileDescriptor() = default;
  explicit FileDescriptor(int fd) : fd_(fd) {}
  ~FileDescriptor() { reset(); }
  FileDescriptor(FileDescriptor&& o) noexcept : fd_(o.release()) {}
  FileDescriptor& operator=(FileDescriptor&& o) noexcept {
    if (this != &o) reset(o.release());
    return *this;
  }
  FileDescriptor(const FileDescriptor&) = delete;
  FileDescriptor& operator=(const FileDescriptor&) = delete;

  int get() const { return fd_; }
  bool valid() const { return fd_ >= 0; }
  int release() {
    const int fd = fd_;
    fd_ = -1;
    return fd;
  }
  void reset(int fd = -1);

 private:
  int fd_ = -1;
};

// Thin wrappers over the syscalls: each returns an error message ("what: strerror") or empty, and
// the errno in `*error_code` when given. No policy here.
namespace socketcan {
// socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW)
std::string open_raw(FileDescriptor& out, int* error_code = nullptr);
// SIOCGIFINDEX on `fd` (any socket).
std::string interface_index(int fd, std::string_view name, int& index, int* error_code = nullptr);
// SIOCGIFFLAGS: whether the interface exists and is IFF_UP.
std::string interface_is_up(int fd, std::string_view name, bool& up, int* error_code = nullptr);
// SIOCGIFMTU: 16 (classic) or 72 (CAN FD).
std::string interface_mtu(int fd, std::string_view name, int& mtu, int* error_code = nullptr);
// setsockopt with the name of the option in the message.
std::string set_option(int fd, int level, int name, const void* value, unsigned size,
                       const char* what, int* error_code = nullptr);
// bind(sockaddr_can{AF_CAN, ifindex}).
std::string bind_raw(int fd, int ifindex, int* error_code = nullptr);
// Applies a filter set: CAN_RAW_FILTER (when non-empty), CAN_RAW_ERR_FILTER, CAN_RAW_JOIN_FILTERS.
std::string apply_filters(int fd, const CanFilterSet& filters, std::uint32_t error_mask,
                          int* error_code = nullptr);
// True for the errno values that mean "the interface went away / went down".
bool is_interface_gone(int error_code);
}  // namespace socketcan

// The kernel error classes asked for by default (CAN_ERR_MASK: every class).
inline constexpr std::uint32_t kAllErrorClasses = 0x1FFFFFFFu;

struct ReceiverOptions {
  std::string interface = "can0";  // SocketCAN interface name
  bool fd_frames = true;           // CAN_RAW_FD_FRAMES: accept CAN FD frames too
  CanFilterSet filters;            // kernel data-frame filters (empty: every frame)
  // CAN_RAW_ERR_FILTER; used when filters.error_mask is 0. 0 here too: no error frames.
  std::uint32_t error_mask = kAllErrorClasses;
  bool receive_own = false;      // CAN_RAW_RECV_OWN_MSGS: also frames this process sent
  std::size_t batch = 64;        // frames per recvmmsg call (1..1024)
  int receive_buffer_bytes = 0;  // SO_RCVBUFFORCE (root) or SO_RCVBUF when > 0; kernel doubles
  bool reconnect = true;         // reopen after the interface went down/away
  std::chrono::milliseconds reconnect_poll{50};  // how often to look while it is down
};

enum class ReceiveStatus {
  kOk,             // frames and/or events appended
  kTimeout,        // nothing arrived before the deadline: the bus is idle
  kInterfaceDown,  // the interface is down (or gone) and did not come back before the deadline
  kError,          // any other failure (see error); the receiver stays usable
};
const char* to_string(ReceiveStatus status);

struct ReceiveResult {
  ReceiveStatus status = ReceiveStatus::kTimeout;
  std::size_t frames = 0;  // data frames appended
  std::size_t events = 0;  // events appended
  std::string error;
  int error_code = 0;
};

struct ReceiverStats {
  std::uint64_t frames = 0;  // data frames (classic + FD)
  std::uint64_t fd_frames = 0;
  std::uint64_t error_frames = 0;        // CAN_ERR_FLAG frames turned into events
  std::uint64_t kernel_drops = 0;        // SO_RXQ_OVFL: frames the socket queue dropped
  std::uint64_t reads = 0;               // recvmmsg calls that returned frames
  std::uint64_t reconnects = 0;          // successful reopenings after the interface came back
  std::uint64_t missing_timestamps = 0;  // frames without a kernel stamp (stamped at read)
};

class SocketCanReceiver {
 public:
  // Opens, configures and binds the socket, or says why not (e.g.
  // "can0: SIOCGIFINDEX: No such device").
  static Expected<SocketCanReceiver> open(const ReceiverOptions& options);

  SocketCanReceiver(SocketCanReceiver&&) noexcept;
  SocketCanReceiver& operator=(SocketCanReceiver&&) noexcept;
  ~SocketCanReceiver();

  // Waits up to `timeout` for the first frame or event, then takes what is queued (up to
  // options.batch frames) without waiting more. Data frames go to `frames`, error frames and
  // connection changes to `events` (both appended, not cleared). Interface down: a kInterfaceDown
  // event, then the receiver reopens when the interface is up again (a kInterfaceUp event).
  ReceiveResult receive(std::vector<CanFrame>& frames, std::vector<BusEvent>& events,
                        std::chrono::nanoseconds timeout);

  ReceiverStats stats() const;
  BusState bus_state() const;
  bool connected() const;     // false while the interface is down
  bool fd_capable() const;    // the interface's MTU is CANFD_MTU
  int native_handle() const;  // -1 while disconnected
  const ReceiverOptions& options() const;

 private:
  struct Impl;
  explicit SocketCanReceiver(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

struct SenderOptions {
  std::string interface = "can0";
  bool fd_frames = false;     // CAN_RAW_FD_FRAMES; required to send FD frames (interface MTU 72)
  bool loopback = true;       // CAN_RAW_LOOPBACK: other sockets on this host see our frames
  int send_buffer_bytes = 0;  // SO_SNDBUF when > 0
  bool reconnect = true;      // reopen on the next send after the interface went down
};

enum class SendStatus { kOk, kTimeout, kInterfaceDown, kError };
const char* to_string(SendStatus status);

struct SendResult {
  SendStatus status = SendStatus::kOk;
  std::string error;
  int error_code = 0;
};

class SocketCanSender {
 public:
  // Opens and binds the socket, or says why not.
  static Expected<SocketCanSender> open(const SenderOptions& options);
  SocketCanSender(SocketCanSender&&) noexcept;
  SocketCanSender& operator=(SocketCanSender&&) noexcept;
  ~SocketCanSender();

  // Sends one frame; waits up to `timeout` while the queue is full (ENOBUFS/EAGAIN). A frame
  // with `error` set is sent with CAN_ERR_FLAG (error-frame injection on a vcan, for tests).
  SendResult send(const CanFrame& frame,
                  std::chrono::nanoseconds timeout = std::chrono::milliseconds(100));
  int native_handle() const;
  std::uint64_t frames_sent() const;

 private:
  struct Impl;
  explicit SocketCanSender(std::unique_ptr<Impl> impl);
  std::optional<SendResult> ensure_open();  // nullopt: a socket is open to write to
  std::unique_ptr<Impl> impl_;
};

}  // namespace ecompass::transport
