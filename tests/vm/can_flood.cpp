// can_flood: random classic CAN frames on a real SocketCAN interface, for the reader flood test
// (tests/vm/flood_can.sh, issue 14). Random 11- and 29-bit ids, random lengths 0..8, random
// payloads, one in 16 a remote frame; ids given with --exclude (the module's own) are never used,
// in either id space, so every flood frame is foreign to the mapping and the reader's counters
// can be checked exactly.
//
// Usage: can_flood [--interface vcan1] [--rate 2000] [--duration 10] [--seed 1]
//                  [--exclude ID[,ID...]]   (ids in hex, e.g. 110,111,112)
// Paced against absolute 1 ms deadlines (catching up when late). Prints the frames sent by kind;
// exit 0 when every frame was sent, 1 on a send failure, 2 on a usage error, 77 when the kernel
// has no SocketCAN.
#include <chrono>
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <thread>

#include "ecompass/transport/socketcan.hpp"

using namespace ecompass::transport;
using Clock = std::chrono::steady_clock;

namespace {

struct Args {
  std::string interface = "vcan1";
  double rate = 2000;      // frames per second
  double duration_s = 10;  // seconds of flood
  unsigned seed = 1;
  std::set<std::uint32_t> exclude;
};

bool parse(int argc, char** argv, Args& a) {
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    if (i + 1 >= argc) return false;
    const std::string v = argv[++i];
    if (k == "--interface") {
      a.interface = v;
    } else if (k == "--rate") {
      a.rate = std::atof(v.c_str());
    } else if (k == "--duration") {
      a.duration_s = std::atof(v.c_str());
    } else if (k == "--seed") {
      a.seed = static_cast<unsigned>(std::strtoul(v.c_str(), nullptr, 10));
    } else if (k == "--exclude") {
      std::stringstream in(v);
      std::string id;
      while (std::getline(in, id, ','))
        a.exclude.insert(static_cast<std::uint32_t>(std::strtoul(id.c_str(), nullptr, 16)));
    } else {
      return false;
    }
  }
  return a.rate > 0 && a.rate <= 1e6 && a.duration_s > 0 && a.duration_s <= 3600;
}

CanFrame random_frame(std::mt19937& rng, const std::set<std::uint32_t>& exclude) {
  CanFrame f;
  f.extended = (rng() & 1U) != 0;
  do {
    f.id = f.extended ? (rng() & 0x1FFFFFFFU) : (rng() & 0x7FFU);
  } while (exclude.count(f.id) != 0);
  f.len = static_cast<std::uint8_t>(rng() % 9);
  f.remote = rng() % 16 == 0;
  if (!f.remote) {
    for (unsigned i = 0; i < f.len; ++i) f.data[i] = static_cast<std::uint8_t>(rng());
  }
  return f;
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  if (!parse(argc, argv, a)) {
    std::fprintf(stderr,
                 "usage: can_flood [--interface IF] [--rate N] [--duration S] [--seed N] "
                 "[--exclude HEX,...]\n");
    return 2;
  }
  SenderOptions o;
  o.interface = a.interface;
  std::string err;
  auto tx = SocketCanSender::open(o);
  err = tx.error();
  if (!tx) {
    std::printf("can_flood: %s\n", err.c_str());
    return err.find("not supported") != std::string::npos ? 77 : 1;
  }
  std::mt19937 rng(a.seed);
  std::uint64_t standard = 0, extended = 0, remote = 0, failures = 0;
  const auto start = Clock::now();
  const auto total = static_cast<std::uint64_t>(a.rate * a.duration_s);
  std::uint64_t sent = 0;
  for (auto tick = start; sent < total; tick += std::chrono::milliseconds(1)) {
    std::this_thread::sleep_until(tick);
    const double due_s = std::chrono::duration<double>(tick - start).count() + 1e-3;
    const auto due = std::min<std::uint64_t>(total, static_cast<std::uint64_t>(a.rate * due_s));
    for (; sent < due; ++sent) {
      const CanFrame f = random_frame(rng, a.exclude);
      const SendResult r = tx->send(f, std::chrono::milliseconds(500));
      if (r.status != SendStatus::kOk) {
        ++failures;
        continue;
      }
      ++(f.extended ? extended : standard);
      remote += f.remote ? 1 : 0;
    }
  }
  const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  std::printf("can_flood: %" PRIu64 " frames sent (%" PRIu64 " standard, %" PRIu64
              " extended, %" PRIu64 " remote) in %.2f s = %.0f frames/s, %" PRIu64
              " send failures\n",
              standard + extended, standard, extended, remote, elapsed,
              (standard + extended) / elapsed, failures);
  return failures == 0 ? 0 : 1;
}
