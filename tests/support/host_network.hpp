// Separate "machines" for multi-host tests: one fresh network namespace per host, each with an
// interface `lan0` (10.77.0.<host + 1>/24) on a bridge that lives in a namespace of its own, and
// nothing else. DDS between two hosts therefore goes over UDP on that LAN (Fast DDS uses shared
// memory only inside one host; PLATFORM.md), and nothing can reach the machine's real network.
// Needs root and `ip`; ok() says whether it was built. Everything is removed on destruction.
#pragma once

#include <string>
#include <vector>

namespace ecompass::test {

class HostNetwork {
 public:
  explicit HostNetwork(int hosts);
  ~HostNetwork();
  HostNetwork(const HostNetwork&) = delete;
  HostNetwork& operator=(const HostNetwork&) = delete;

  bool ok() const { return ok_; }
  // Whether this machine can build one at all (root and the ip tool); say why when not.
  static bool available(std::string& why_not);
  // argv run on host `host` (0-based), without the loopback whitelist: the namespace confines it.
  std::vector<std::string> on(int host, std::vector<std::string> argv) const;
  std::string address(int host) const { return "10.77.0." + std::to_string(host + 1); }
  static constexpr const char* kInterface = "lan0";

 private:
  std::string hub_;
  std::vector<std::string> hosts_;
  bool ok_ = false;
};

}  // namespace ecompass::test
