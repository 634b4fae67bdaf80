// Separate "machines" for multi-host tests: one fresh network namespace per host, each with an
// interface `lan0` (10.77.0.<host + 1>/24) on a bridge that lives in a namespace of its own, and
// nothing else. DDS between two hosts therefore goes over UDP on that LAN (Fast DDS uses shared
// memory only inside one host; PLATFORM.md), and nothing can reach the machine's real network.
// The LAN's MTU is 65535, so a capture holds each RTPS datagram whole (no IP fragments that could
// split a string a test looks for). Needs root and `ip`. Namespaces are named
// ec-<pid>-<random>-...; construction first removes those of processes that no longer run (a
// test killed by a timeout), and everything is removed on destruction.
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

  // Whether this machine can build one at all (root and the ip tool); says why not.
  static bool available(std::string& why_not);
  // Empty when the network was built, else the command that failed.
  const std::string& error() const { return error_; }
  bool ok() const { return error_.empty(); }
  // argv run on host `host` (0-based), without the loopback whitelist: the namespace confines it.
  std::vector<std::string> on(int host, std::vector<std::string> argv) const;
  std::string address(int host) const { return "10.77.0." + std::to_string(host + 1); }
  static constexpr const char* kInterface = "lan0";

  // Whether nftables can be used here (the nft tool); says why not.
  static bool nftables_available(std::string& why_not);
  // A LAN whose switch forwards no multicast: an nftables rule in the bridge drops every IPv4
  // multicast datagram (224.0.0.0/4) between hosts, counting what it drops. (`ip link set
  // multicast off` does not stop Fast DDS from sending it: PLATFORM.md.) False, with error(),
  // when nft fails.
  bool drop_multicast();
  // Multicast datagrams the rule of drop_multicast() has dropped so far (-1: no such rule).
  long multicast_dropped() const;
  // The host's cable pulled at the switch: its bridge port down (its lan0 loses carrier), and
  // plugged in again. False, with error(), when ip fails.
  bool cut_link(int host);
  bool restore_link(int host);

 private:
  bool run(const std::string& command);
  std::string port(int host) const { return "p" + std::to_string(host); }

  std::string hub_;
  std::vector<std::string> hosts_;
  std::string error_;
};

}  // namespace ecompass::test
