#include "ecompass/transport/socketcan.hpp"

#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <thread>

// Older libc headers may lack these.
#ifndef SO_RXQ_OVFL
#define SO_RXQ_OVFL 40
#endif
#ifndef SO_RCVBUFFORCE
#define SO_RCVBUFFORCE 33
#endif

namespace ecompass::transport {

void FileDescriptor::reset(int fd) {
  if (fd_ >= 0) ::close(fd_);
  fd_ = fd;
}

namespace socketcan {
namespace {

std::string sys_error(std::string_view what, int err, int* error_code) {
  if (error_code) *error_code = err;
  return std::string(what) + ": " + std::strerror(err);
}

std::string fill_ifreq(std::string_view name, ifreq& ifr, int* error_code) {
  std::memset(&ifr, 0, sizeof ifr);
  if (name.empty() || name.size() >= IFNAMSIZ) {
    if (error_code) *error_code = EINVAL;
    return "interface name '" + std::string(name) + "' must have 1.." +
           std::to_string(IFNAMSIZ - 1) + " characters";
  }
  std::memcpy(ifr.ifr_name, name.data(), name.size());
  return {};
}

}  // namespace

std::string open_raw(FileDescriptor& out, int* error_code) {
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) return sys_error("socket(PF_CAN, SOCK_RAW, CAN_RAW)", errno, error_code);
  out.reset(fd);
  return {};
}

std::string interface_index(int fd, std::string_view name, int& index, int* error_code) {
  ifreq ifr;
  if (auto e = fill_ifreq(name, ifr, error_code); !e.empty()) return e;
  if (::ioctl(fd, SIOCGIFINDEX, &ifr) < 0)
    return sys_error(std::string(name) + ": SIOCGIFINDEX", errno, error_code);
  index = ifr.ifr_ifindex;
  return {};
}

std::string interface_is_up(int fd, std::string_view name, bool& up, int* error_code) {
  ifreq ifr;
  if (auto e = fill_ifreq(name, ifr, error_code); !e.empty()) return e;
  if (::ioctl(fd, SIOCGIFFLAGS, &ifr) < 0)
    return sys_error(std::string(name) + ": SIOCGIFFLAGS", errno, error_code);
  up = (ifr.ifr_flags & IFF_UP) != 0;
  return {};
}

std::string interface_mtu(int fd, std::string_view name, int& mtu, int* error_code) {
  ifreq ifr;
  if (auto e = fill_ifreq(name, ifr, error_code); !e.empty()) return e;
  if (::ioctl(fd, SIOCGIFMTU, &ifr) < 0)
    return sys_error(std::string(name) + ": SIOCGIFMTU", errno, error_code);
  mtu = ifr.ifr_mtu;
  return {};
}

std::string set_option(int fd, int level, int name, const void* value, unsigned size,
                       const char* what, int* error_code) {
  if (::setsockopt(fd, level, name, value, static_cast<socklen_t>(size)) < 0)
    return sys_error(std::string("setsockopt(") + what + ")", errno, error_code);
  return {};
}

std::string bind_raw(int fd, int ifindex, int* error_code) {
  sockaddr_can addr;
  std::memset(&addr, 0, sizeof addr);
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifindex;
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) < 0)
    return sys_error("bind(AF_CAN)", errno, error_code);
  return {};
}

std::string apply_filters(int fd, const CanFilterSet& filters, std::uint32_t error_mask,
                          int* error_code) {
  if (!filters.filters.empty()) {
    std::vector<can_filter> k(filters.filters.size());
    for (std::size_t i = 0; i < k.size(); ++i) {
      k[i].can_id = filters.filters[i].can_id;
      k[i].can_mask = filters.filters[i].can_mask;
    }
    if (auto e = set_option(fd, SOL_CAN_RAW, CAN_RAW_FILTER, k.data(),
                            static_cast<unsigned>(k.size() * sizeof(can_filter)), "CAN_RAW_FILTER",
                            error_code);
        !e.empty())
      return e;
  }
  const can_err_mask_t mask = error_mask & CAN_ERR_MASK;
  if (auto e = set_option(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &mask, sizeof mask,
                          "CAN_RAW_ERR_FILTER", error_code);
      !e.empty())
    return e;
  if (filters.join) {
    const int on = 1;
    if (auto e = set_option(fd, SOL_CAN_RAW, CAN_RAW_JOIN_FILTERS, &on, sizeof on,
                            "CAN_RAW_JOIN_FILTERS", error_code);
        !e.empty())
      return e;
  }
  return {};
}

bool is_interface_gone(int e) {
  return e == ENETDOWN || e == ENODEV || e == ENXIO || e == ENETUNREACH;
}

}  // namespace socketcan

const char* to_string(ReceiveStatus s) {
  switch (s) {
    case ReceiveStatus::kOk:
      return "ok";
    case ReceiveStatus::kTimeout:
      return "timeout";
    case ReceiveStatus::kInterfaceDown:
      return "interface down";
    case ReceiveStatus::kError:
      return "error";
  }
  return "?";
}

const char* to_string(SendStatus s) {
  switch (s) {
    case SendStatus::kOk:
      return "ok";
    case SendStatus::kTimeout:
      return "timeout";
    case SendStatus::kInterfaceDown:
      return "interface down";
    case SendStatus::kError:
      return "error";
  }
  return "?";
}

namespace {

std::int64_t realtime_ns() {
  timespec ts;
  ::clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// Opens and configures a receive socket; all-or-nothing (the descriptor closes on any error).
std::string open_receive_socket(const ReceiverOptions& o, FileDescriptor& out, bool& fd_capable,
                                int* error_code) {
  using namespace socketcan;
  FileDescriptor fd;
  if (auto e = open_raw(fd, error_code); !e.empty()) return e;
  int index = 0;
  if (auto e = interface_index(fd.get(), o.interface, index, error_code); !e.empty()) return e;
  int mtu = 0;
  if (auto e = interface_mtu(fd.get(), o.interface, mtu, error_code); !e.empty()) return e;
  fd_capable = mtu >= static_cast<int>(CANFD_MTU);
  const int on = 1;
  if (o.fd_frames) {
    if (auto e = set_option(fd.get(), SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof on,
                            "CAN_RAW_FD_FRAMES", error_code);
        !e.empty())
      return e;
  }
  if (o.receive_own) {
    if (auto e = set_option(fd.get(), SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &on, sizeof on,
                            "CAN_RAW_RECV_OWN_MSGS", error_code);
        !e.empty())
      return e;
  }
  const std::uint32_t err_mask = o.filters.error_mask != 0 ? o.filters.error_mask : o.error_mask;
  if (auto e = apply_filters(fd.get(), o.filters, err_mask, error_code); !e.empty()) return e;
  if (auto e = set_option(fd.get(), SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on, "SO_TIMESTAMPNS",
                          error_code);
      !e.empty())
    return e;
  if (auto e =
          set_option(fd.get(), SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof on, "SO_RXQ_OVFL", error_code);
      !e.empty())
    return e;
  if (o.receive_buffer_bytes > 0) {
    const int size = o.receive_buffer_bytes;
    // SO_RCVBUFFORCE passes rmem_max when privileged; fall back to the capped SO_RCVBUF.
    if (!set_option(fd.get(), SOL_SOCKET, SO_RCVBUFFORCE, &size, sizeof size, "SO_RCVBUFFORCE")
             .empty()) {
      if (auto e = set_option(fd.get(), SOL_SOCKET, SO_RCVBUF, &size, sizeof size, "SO_RCVBUF",
                              error_code);
          !e.empty())
        return e;
    }
  }
  if (auto e = bind_raw(fd.get(), index, error_code); !e.empty()) return o.interface + ": " + e;
  out = std::move(fd);
  return {};
}

}  // namespace

// ---- receiver -----------------------------------------------------------------------------------
struct SocketCanReceiver::Impl {
  ReceiverOptions options;
  FileDescriptor fd;
  bool fd_capable = false;
  ReceiverStats stats;
  BusStateTracker tracker;
  std::uint32_t last_drop_count = 0;
  bool drop_count_seen = false;
  // recvmmsg buffers, reused.
  std::vector<canfd_frame> frames;
  std::vector<iovec> iov;
  std::vector<mmsghdr> msgs;
  std::vector<char> control;
  std::size_t control_size = 0;

  void setup_buffers() {
    const std::size_t n = std::clamp<std::size_t>(options.batch, 1, 1024);
    frames.assign(n, canfd_frame{});
    iov.assign(n, iovec{});
    msgs.assign(n, mmsghdr{});
    control_size = CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(std::uint32_t)) + 64;
    control.assign(n * control_size, 0);
  }

  void event(std::vector<BusEvent>& events, BusEventKind kind, std::uint64_t count = 0) {
    BusEvent e;
    e.kind = kind;
    e.stamp_ns = realtime_ns();
    e.count = count;
    tracker.apply(e);
    events.push_back(e);
  }

  // Reopens when the interface is back up. True when connected.
  bool try_reconnect(std::vector<BusEvent>& events) {
    FileDescriptor probe;
    if (!socketcan::open_raw(probe).empty()) return false;
    bool up = false;
    if (!socketcan::interface_is_up(probe.get(), options.interface, up).empty() || !up)
      return false;
    FileDescriptor fresh;
    bool capable = false;
    if (!open_receive_socket(options, fresh, capable, nullptr).empty()) return false;
    fd = std::move(fresh);
    fd_capable = capable;
    drop_count_seen = false;
    ++stats.reconnects;
    event(events, BusEventKind::kInterfaceUp);
    return true;
  }

  // One recvmmsg; returns frames+events count, or -errno.
  int read_batch(std::vector<CanFrame>& out, std::vector<BusEvent>& events) {
    const std::size_t n = frames.size();
    for (std::size_t i = 0; i < n; ++i) {
      iov[i].iov_base = &frames[i];
      iov[i].iov_len = sizeof(canfd_frame);
      std::memset(&msgs[i], 0, sizeof(mmsghdr));
      msgs[i].msg_hdr.msg_iov = &iov[i];
      msgs[i].msg_hdr.msg_iovlen = 1;
      msgs[i].msg_hdr.msg_control = control.data() + i * control_size;
      msgs[i].msg_hdr.msg_controllen = control_size;
    }
    const int got =
        ::recvmmsg(fd.get(), msgs.data(), static_cast<unsigned>(n), MSG_DONTWAIT, nullptr);
    if (got < 0) return -errno;
    if (got > 0) ++stats.reads;
    int produced = 0;
    for (int i = 0; i < got; ++i) {
      const mmsghdr& m = msgs[static_cast<std::size_t>(i)];
      const canfd_frame& k = frames[static_cast<std::size_t>(i)];
      if (m.msg_len != CAN_MTU && m.msg_len != CANFD_MTU) continue;  // not a CAN frame
      CanFrame f;
      f.stamp_ns = 0;
      for (cmsghdr* c = CMSG_FIRSTHDR(&m.msg_hdr); c;
           c = CMSG_NXTHDR(const_cast<msghdr*>(&m.msg_hdr), c)) {
        if (c->cmsg_level != SOL_SOCKET) continue;
        if (c->cmsg_type == SO_TIMESTAMPNS) {
          timespec ts;
          std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
          f.stamp_ns = static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
        } else if (c->cmsg_type == SO_RXQ_OVFL) {
          std::uint32_t drops;
          std::memcpy(&drops, CMSG_DATA(c), sizeof drops);
          if (drop_count_seen && drops != last_drop_count) {
            const std::uint32_t delta = drops - last_drop_count;
            stats.kernel_drops += delta;
            event(events, BusEventKind::kKernelDrops, delta);
            ++produced;
          }
          last_drop_count = drops;
          drop_count_seen = true;
        }
      }
      if (f.stamp_ns == 0) {
        f.stamp_ns = realtime_ns();
        ++stats.missing_timestamps;
      }
      f.fd = m.msg_len == CANFD_MTU;
      f.extended = (k.can_id & CAN_EFF_FLAG) != 0;
      f.remote = !f.fd && (k.can_id & CAN_RTR_FLAG) != 0;
      f.error = (k.can_id & CAN_ERR_FLAG) != 0;
      f.id = f.error ? (k.can_id & CAN_ERR_MASK)
                     : (f.extended ? (k.can_id & CAN_EFF_MASK) : (k.can_id & CAN_SFF_MASK));
      f.len = std::min<std::uint8_t>(k.len, f.fd ? CANFD_MAX_DLEN : CAN_MAX_DLEN);
      if (f.fd) {
        f.brs = (k.flags & CANFD_BRS) != 0;
        f.esi = (k.flags & CANFD_ESI) != 0;
      }
      std::memcpy(f.data.data(), k.data, f.len);
      if (f.error) {
        ++stats.error_frames;
        for (const BusEvent& e : decode_error_frame(f)) {
          tracker.apply(e);
          events.push_back(e);
          ++produced;
        }
        continue;
      }
      ++stats.frames;
      if (f.fd) ++stats.fd_frames;
      out.push_back(f);
      ++produced;
    }
    return produced;
  }
};

SocketCanReceiver::SocketCanReceiver(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
SocketCanReceiver::SocketCanReceiver(SocketCanReceiver&&) noexcept = default;
SocketCanReceiver& SocketCanReceiver::operator=(SocketCanReceiver&&) noexcept = default;
SocketCanReceiver::~SocketCanReceiver() = default;

Expected<SocketCanReceiver> SocketCanReceiver::open(const ReceiverOptions& options) {
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  if (auto e = open_receive_socket(options, impl->fd, impl->fd_capable, nullptr); !e.empty())
    return Unexpected(e);
  impl->setup_buffers();
  return SocketCanReceiver(std::move(impl));
}

ReceiveResult SocketCanReceiver::receive(std::vector<CanFrame>& frames,
                                         std::vector<BusEvent>& events,
                                         std::chrono::nanoseconds timeout) {
  Impl& d = *impl_;
  ReceiveResult r;
  const std::size_t frames_before = frames.size();
  const std::size_t events_before = events.size();
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  auto finish = [&](ReceiveStatus s) {
    r.frames = frames.size() - frames_before;
    r.events = events.size() - events_before;
    r.status = (r.frames + r.events) > 0 && s != ReceiveStatus::kError ? ReceiveStatus::kOk : s;
    return r;
  };
  while (true) {
    if (!d.fd.valid()) {
      // Disconnected: look for the interface until the deadline.
      if (!d.options.reconnect) {
        r.error = d.options.interface + ": interface down (reconnect disabled)";
        return finish(ReceiveStatus::kInterfaceDown);
      }
      if (!d.try_reconnect(events)) {
        const auto now = std::chrono::steady_clock::now();
        if (now >= deadline || events.size() > events_before)
          return finish(ReceiveStatus::kInterfaceDown);
        std::this_thread::sleep_for(
            std::min<std::chrono::nanoseconds>(d.options.reconnect_poll, deadline - now));
        continue;
      }
      return finish(ReceiveStatus::kOk);  // the kInterfaceUp event, at once
    }
    const auto now = std::chrono::steady_clock::now();
    const auto left = deadline > now ? deadline - now : std::chrono::nanoseconds(0);
    pollfd p{d.fd.get(), POLLIN, 0};
    const auto left_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(left).count();
    timespec ts{static_cast<time_t>(left_ns / 1'000'000'000),
                static_cast<long>(left_ns % 1'000'000'000)};
    const int pr = ::ppoll(&p, 1, &ts, nullptr);
    if (pr < 0) {
      if (errno == EINTR) continue;
      r.error_code = errno;
      r.error = std::string("ppoll: ") + std::strerror(errno);
      return finish(ReceiveStatus::kError);
    }
    if (pr == 0) return finish(ReceiveStatus::kTimeout);
    const int got = d.read_batch(frames, events);
    if (got > 0) return finish(ReceiveStatus::kOk);
    if (got == 0 || got == -EAGAIN || got == -EINTR) {
      if (std::chrono::steady_clock::now() >= deadline) return finish(ReceiveStatus::kTimeout);
      continue;
    }
    const int err = -got;
    if (socketcan::is_interface_gone(err)) {
      d.fd.reset();
      d.event(events, BusEventKind::kInterfaceDown);
      if (!d.options.reconnect) {
        r.error = d.options.interface + ": " + std::strerror(err);
        r.error_code = err;
        return finish(ReceiveStatus::kInterfaceDown);
      }
      // Report the event at once; the next call reconnects.
      r.error = d.options.interface + ": " + std::strerror(err);
      r.error_code = err;
      r.frames = frames.size() - frames_before;
      r.events = events.size() - events_before;
      r.status = ReceiveStatus::kInterfaceDown;
      return r;
    }
    r.error_code = err;
    r.error = std::string("recvmmsg: ") + std::strerror(err);
    return finish(ReceiveStatus::kError);
  }
}

ReceiverStats SocketCanReceiver::stats() const {
  return impl_->stats;
}
BusState SocketCanReceiver::bus_state() const {
  return impl_->tracker.state();
}
bool SocketCanReceiver::connected() const {
  return impl_->fd.valid();
}
bool SocketCanReceiver::fd_capable() const {
  return impl_->fd_capable;
}
int SocketCanReceiver::native_handle() const {
  return impl_->fd.get();
}
const ReceiverOptions& SocketCanReceiver::options() const {
  return impl_->options;
}

// ---- sender -------------------------------------------------------------------------------------
namespace {

std::string open_send_socket(const SenderOptions& o, FileDescriptor& out, int* error_code) {
  using namespace socketcan;
  FileDescriptor fd;
  if (auto e = open_raw(fd, error_code); !e.empty()) return e;
  int index = 0;
  if (auto e = interface_index(fd.get(), o.interface, index, error_code); !e.empty()) return e;
  if (o.fd_frames) {
    int mtu = 0;
    if (auto e = interface_mtu(fd.get(), o.interface, mtu, error_code); !e.empty()) return e;
    if (mtu < static_cast<int>(CANFD_MTU)) {
      if (error_code) *error_code = EINVAL;
      return o.interface + ": not CAN FD capable (MTU " + std::to_string(mtu) + ", needs " +
             std::to_string(CANFD_MTU) + ")";
    }
    const int on = 1;
    if (auto e = set_option(fd.get(), SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof on,
                            "CAN_RAW_FD_FRAMES", error_code);
        !e.empty())
      return e;
  }
  const int loopback = o.loopback ? 1 : 0;
  if (auto e = set_option(fd.get(), SOL_CAN_RAW, CAN_RAW_LOOPBACK, &loopback, sizeof loopback,
                          "CAN_RAW_LOOPBACK", error_code);
      !e.empty())
    return e;
  // A sender never reads: receive nothing, so its queue cannot fill up.
  if (auto e = set_option(fd.get(), SOL_CAN_RAW, CAN_RAW_FILTER, nullptr, 0, "CAN_RAW_FILTER",
                          error_code);
      !e.empty())
    return e;
  if (o.send_buffer_bytes > 0) {
    const int size = o.send_buffer_bytes;
    if (auto e = set_option(fd.get(), SOL_SOCKET, SO_SNDBUF, &size, sizeof size, "SO_SNDBUF",
                            error_code);
        !e.empty())
      return e;
  }
  if (auto e = bind_raw(fd.get(), index, error_code); !e.empty()) return o.interface + ": " + e;
  out = std::move(fd);
  return {};
}

}  // namespace

struct SocketCanSender::Impl {
  SenderOptions options;
  FileDescriptor fd;
  std::uint64_t sent = 0;
};

SocketCanSender::SocketCanSender(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
SocketCanSender::SocketCanSender(SocketCanSender&&) noexcept = default;
SocketCanSender& SocketCanSender::operator=(SocketCanSender&&) noexcept = default;
SocketCanSender::~SocketCanSender() = default;

Expected<SocketCanSender> SocketCanSender::open(const SenderOptions& options) {
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  if (auto e = open_send_socket(options, impl->fd, nullptr); !e.empty()) return Unexpected(e);
  return SocketCanSender(std::move(impl));
}

namespace {

// The kernel's frame for `f` and its write size, or the reason `f` cannot be sent (EINVAL).
std::string to_kernel_frame(const CanFrame& f, canfd_frame& k, std::size_t& size) {
  std::memset(&k, 0, sizeof k);
  if (f.error) {
    k.can_id = (f.id & CAN_ERR_MASK) | CAN_ERR_FLAG;
  } else if (f.extended) {
    k.can_id = (f.id & CAN_EFF_MASK) | CAN_EFF_FLAG;
  } else {
    k.can_id = f.id & CAN_SFF_MASK;
  }
  if (f.remote && !f.fd) k.can_id |= CAN_RTR_FLAG;
  if (f.fd) {
    if (!is_valid_fd_length(f.len)) return "invalid CAN FD length " + std::to_string(f.len);
    k.flags = static_cast<std::uint8_t>((f.brs ? CANFD_BRS : 0) | (f.esi ? CANFD_ESI : 0));
    size = CANFD_MTU;
  } else {
    if (f.len > CAN_MAX_DLEN) return "classic CAN frame longer than 8 bytes";
    size = CAN_MTU;
  }
  k.len = f.len;
  if (!f.remote) std::memcpy(k.data, f.data.data(), f.len);
  return {};
}

SendResult send_failure(SendStatus status, std::string error, int error_code) {
  SendResult r;
  r.status = status;
  r.error = std::move(error);
  r.error_code = error_code;
  return r;
}

}  // namespace

// A socket to write to: the open one, else (with reconnect) a fresh one; else why not.
std::optional<SendResult> SocketCanSender::ensure_open() {
  Impl& d = *impl_;
  if (d.fd.valid()) return std::nullopt;
  if (!d.options.reconnect)
    return send_failure(SendStatus::kInterfaceDown, d.options.interface + ": interface down", 0);
  FileDescriptor fresh;
  int code = 0;
  if (auto e = open_send_socket(d.options, fresh, &code); !e.empty()) {
    const bool gone = socketcan::is_interface_gone(code) || code == ENODEV;
    return send_failure(gone ? SendStatus::kInterfaceDown : SendStatus::kError, e, code);
  }
  d.fd = std::move(fresh);
  return std::nullopt;
}

SendResult SocketCanSender::send(const CanFrame& f, std::chrono::nanoseconds timeout) {
  if (auto failed = ensure_open()) return *failed;
  Impl& d = *impl_;
  canfd_frame k;
  std::size_t size = 0;
  if (auto e = to_kernel_frame(f, k, size); !e.empty())
    return send_failure(SendStatus::kError, e, EINVAL);
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (true) {
    const ssize_t n = ::write(d.fd.get(), &k, size);
    if (n == static_cast<ssize_t>(size)) {
      ++d.sent;
      return {};
    }
    const int err = n < 0 ? errno : EIO;
    if (err == EINTR) continue;
    if (err == ENOBUFS || err == EAGAIN) {
      // Queue full: ENOBUFS does not wake poll(), so back off briefly and retry.
      if (std::chrono::steady_clock::now() >= deadline)
        return send_failure(SendStatus::kTimeout, d.options.interface + ": transmit queue full",
                            err);
      pollfd p{d.fd.get(), POLLOUT, 0};
      ::poll(&p, 1, 0);
      std::this_thread::sleep_for(std::chrono::microseconds(50));
      continue;
    }
    const bool gone = socketcan::is_interface_gone(err);
    if (gone) d.fd.reset();
    return send_failure(gone ? SendStatus::kInterfaceDown : SendStatus::kError,
                        d.options.interface + ": write: " + std::strerror(err), err);
  }
}

int SocketCanSender::native_handle() const {
  return impl_->fd.get();
}
std::uint64_t SocketCanSender::frames_sent() const {
  return impl_->sent;
}

}  // namespace ecompass::transport
