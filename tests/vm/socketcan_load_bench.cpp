// socketcan_load_bench: zero-loss receive at 100 % load of a 1 Mbit/s bus, on a real SocketCAN
// socket (run inside the VM harness: tests/vm/run_in_vm.sh, or tests/vm/bench_zero_loss.sh).
//
// Usage: socketcan_load_bench [--duration S] [--interface vcan1] [--rate 8000] [--batch 64]
//                             [--rcvbuf BYTES] [S]
//   --duration S / S   seconds of load (default 60)
//   --interface IF     SocketCAN interface (default vcan1; any vcan or a real bus)
//   --rate N           frames per second sent (default 8000: classic 8-byte frames with 11-bit
//                      ids are ~111 bits + stuffing ~125 bits, so 8,000/s is 100 % of 1 Mbit/s)
//   --batch N          recvmmsg batch of the receiver (default 64)
//   --rcvbuf BYTES     receiver SO_RCVBUF(FORCE) (default 1048576; 0 = kernel default)
// A sender thread writes classic 8-byte frames paced against absolute deadlines (1 ms ticks,
// catching up when late); the payload carries a 32-bit sequence number (bytes 0-3, little endian)
// and its complement (bytes 4-7). The receiver (SocketCanReceiver, the project's socket) counts
// frames lost (sequence gaps and the tail not received), duplicates, reordering and kernel drops
// (SO_RXQ_OVFL), and prints the figures. Exit 0 when nothing was lost and the sender reached at
// least 95 % of the target rate, 1 otherwise, 77 when the kernel has no SocketCAN (skip).
#include <sys/resource.h>

#include <atomic>
#include <chrono>
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "ecompass/transport/socketcan.hpp"

using namespace ecompass::transport;
using Clock = std::chrono::steady_clock;

namespace {

struct Args {
  double duration_s = 60;
  std::string interface = "vcan1";
  double rate = 8000;
  std::size_t batch = 64;
  int rcvbuf = 1 << 20;
};

bool parse(int argc, char** argv, Args& a) {
  for (int i = 1; i < argc; ++i) {
    std::string k = argv[i];
    auto value = [&]() -> const char* { return i + 1 < argc ? argv[++i] : nullptr; };
    const char* v = nullptr;
    if (k == "--duration" && (v = value())) {
      a.duration_s = std::atof(v);
    } else if (k == "--interface" && (v = value())) {
      a.interface = v;
    } else if (k == "--rate" && (v = value())) {
      a.rate = std::atof(v);
    } else if (k == "--batch" && (v = value())) {
      a.batch = static_cast<std::size_t>(std::atol(v));
    } else if (k == "--rcvbuf" && (v = value())) {
      a.rcvbuf = std::atoi(v);
    } else if (!k.empty() && k[0] != '-') {
      a.duration_s = std::atof(k.c_str());
    } else {
      std::fprintf(
          stderr, "usage: %s [--duration S] [--interface IF] [--rate N] [--batch N] [--rcvbuf B]\n",
          argv[0]);
      return false;
    }
  }
  return a.duration_s > 0 && a.rate > 0 && a.batch > 0;
}

double cpu_seconds() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
         static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec) * 1e-6;
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  if (!parse(argc, argv, a)) return 2;
  {
    FileDescriptor probe;
    if (auto e = socketcan::open_raw(probe); !e.empty()) {
      std::printf("SKIP: no SocketCAN in this kernel (%s); run inside tests/vm/run_in_vm.sh\n",
                  e.c_str());
      return 77;
    }
  }
  std::string err;
  ReceiverOptions ro;
  ro.interface = a.interface;
  ro.batch = a.batch;
  ro.receive_buffer_bytes = a.rcvbuf;
  ro.fd_frames = false;
  ro.filters.filters.push_back(CanFilter{0x7A5, 0x7FF | 0x80000000u | 0x40000000u});
  auto rx = SocketCanReceiver::open(ro);
  err = rx.error();
  if (!rx) {
    std::printf("FAIL: receiver: %s\n", err.c_str());
    return 1;
  }
  SenderOptions so;
  so.interface = a.interface;
  auto tx = SocketCanSender::open(so);
  err = tx.error();
  if (!tx) {
    std::printf("FAIL: sender: %s\n", err.c_str());
    return 1;
  }

  const auto total = static_cast<std::uint64_t>(a.duration_s * a.rate);
  std::atomic<std::uint64_t> sent{0};
  std::atomic<bool> sender_done{false};
  std::uint64_t send_timeouts = 0, send_errors = 0;
  std::string send_error;
  const auto t0 = Clock::now();
  std::thread sender([&] {
    CanFrame f;
    f.id = 0x7A5;
    f.len = 8;
    const double per_ns = a.rate / 1e9;
    std::uint64_t seq = 0;
    auto tick = t0;
    while (seq < total) {
      tick += std::chrono::milliseconds(1);
      std::this_thread::sleep_until(tick);
      // Everything due by now (catches up after a late wake-up).
      const auto due_ns =
          std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - t0).count();
      std::uint64_t due = static_cast<std::uint64_t>(static_cast<double>(due_ns) * per_ns);
      if (due > total) due = total;
      for (; seq < due; ++seq) {
        const auto s = static_cast<std::uint32_t>(seq);
        const std::uint32_t c = ~s;
        std::memcpy(f.data.data(), &s, 4);
        std::memcpy(f.data.data() + 4, &c, 4);
        const SendResult r = tx->send(f, std::chrono::milliseconds(500));
        if (r.status == SendStatus::kTimeout) {
          ++send_timeouts;
        } else if (r.status != SendStatus::kOk) {
          ++send_errors;
          send_error = r.error;
        }
        sent.store(seq + 1, std::memory_order_relaxed);
      }
    }
    sender_done = true;
  });

  std::vector<CanFrame> frames;
  frames.reserve(1024);
  std::vector<BusEvent> events;
  std::uint64_t received = 0, duplicates = 0, reordered = 0, gaps = 0, corrupt = 0;
  std::int64_t expected_next = 0;
  std::vector<bool> seen(total, false);
  std::size_t max_batch = 0;
  std::uint64_t batches = 0;
  auto last_progress = Clock::now();
  const double cpu0 = cpu_seconds();
  while (true) {
    frames.clear();
    const ReceiveResult r = rx->receive(frames, events, std::chrono::milliseconds(200));
    if (r.status == ReceiveStatus::kError || r.status == ReceiveStatus::kInterfaceDown) {
      std::printf("FAIL: receive: %s: %s\n", to_string(r.status), r.error.c_str());
      break;
    }
    if (!frames.empty()) {
      ++batches;
      max_batch = std::max(max_batch, frames.size());
      last_progress = Clock::now();
    }
    for (const auto& f : frames) {
      std::uint32_t s, c;
      std::memcpy(&s, f.data.data(), 4);
      std::memcpy(&c, f.data.data() + 4, 4);
      if (f.len != 8 || c != ~s || s >= total) {
        ++corrupt;
        continue;
      }
      if (seen[s]) {
        ++duplicates;
        continue;
      }
      seen[s] = true;
      ++received;
      if (static_cast<std::int64_t>(s) < expected_next) ++reordered;
      if (static_cast<std::int64_t>(s) > expected_next) ++gaps;
      expected_next = std::max<std::int64_t>(expected_next, static_cast<std::int64_t>(s) + 1);
    }
    if (received >= total) break;
    // After the sender finished, wait up to 2 s of silence for the tail.
    if (sender_done && Clock::now() - last_progress > std::chrono::seconds(2)) break;
  }
  const double cpu = cpu_seconds() - cpu0;
  const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
  sender.join();
  const std::uint64_t n_sent = sent.load();
  const std::uint64_t lost = n_sent - std::min(n_sent, received);
  const ReceiverStats st = rx->stats();
  const double send_rate = static_cast<double>(n_sent) / a.duration_s;

  std::printf(
      "socketcan_load_bench: interface %s, %.0f s at %.0f frames/s target (classic, 8 bytes)\n",
      a.interface.c_str(), a.duration_s, a.rate);
  std::printf("  frames sent        %" PRIu64
              " (%.0f frames/s, %.1f %% of target; send timeouts %" PRIu64 ", errors %" PRIu64
              "%s%s)\n",
              n_sent, send_rate, 100.0 * send_rate / a.rate, send_timeouts, send_errors,
              send_error.empty() ? "" : ": ", send_error.c_str());
  std::printf("  frames received    %" PRIu64 "\n", received);
  std::printf("  frames lost        %" PRIu64 " (sequence gaps %" PRIu64
              ", kernel drops SO_RXQ_OVFL %" PRIu64 ")\n",
              lost, gaps, st.kernel_drops);
  std::printf("  duplicates %" PRIu64 ", reordered %" PRIu64 ", corrupt %" PRIu64 "\n", duplicates,
              reordered, corrupt);
  std::printf("  recvmmsg reads     %" PRIu64 " (mean %.1f frames/read, max %zu, batch %zu)\n",
              st.reads,
              st.reads ? static_cast<double>(received) / static_cast<double>(st.reads) : 0.0,
              max_batch, a.batch);
  std::printf("  wall %.1f s, process CPU %.1f s (%.0f %% of one core, sender + receiver)\n", wall,
              cpu, 100.0 * cpu / wall);
  const bool ok = lost == 0 && duplicates == 0 && corrupt == 0 && send_rate >= 0.95 * a.rate;
  std::printf(
      "%s: %s\n", ok ? "PASS" : "FAIL",
      ok ? "zero frames lost at the target load" : "frames lost or target rate not reached");
  return ok ? 0 : 1;
}
