#include "host_network.hpp"

#include <unistd.h>

#include <cstdlib>

namespace ecompass::test {
namespace {
bool sh(const std::string& command) { return std::system((command + " >/dev/null 2>&1").c_str()) == 0; }
}  // namespace

bool HostNetwork::available(std::string& why_not) {
  if (::geteuid() != 0) {
    why_not = "needs root to create network namespaces";
    return false;
  }
  if (!sh("command -v ip")) {
    why_not = "the ip tool (Debian package iproute2) is not installed";
    return false;
  }
  return true;
}

HostNetwork::HostNetwork(int hosts) {
  const std::string tag = std::to_string(::getpid());
  hub_ = "ec-hub-" + tag;
  ok_ = sh("ip netns add " + hub_) && sh("ip -n " + hub_ + " link add br0 type bridge") &&
        // Multicast (SPDP discovery) must reach every port, not only those that joined by IGMP.
        sh("ip -n " + hub_ + " link set br0 type bridge mcast_snooping 0") &&
        sh("ip -n " + hub_ + " link set br0 up");
  for (int i = 0; ok_ && i < hosts; ++i) {
    const std::string ns = "ec-host" + std::to_string(i) + "-" + tag;
    const std::string port = "p" + std::to_string(i);
    hosts_.push_back(ns);
    ok_ = sh("ip netns add " + ns) &&
          sh("ip -n " + hub_ + " link add " + port + " type veth peer name " + kInterface + " netns " + ns) &&
          sh("ip -n " + hub_ + " link set " + port + " master br0") && sh("ip -n " + hub_ + " link set " + port + " up") &&
          sh("ip -n " + ns + " addr add " + address(i) + "/24 dev " + kInterface) &&
          sh("ip -n " + ns + " link set " + kInterface + " up") && sh("ip -n " + ns + " link set lo up");
  }
}

HostNetwork::~HostNetwork() {
  for (const auto& ns : hosts_) sh("ip netns delete " + ns);
  sh("ip netns delete " + hub_);
}

std::vector<std::string> HostNetwork::on(int host, std::vector<std::string> argv) const {
  std::vector<std::string> v{"/usr/bin/env", "ip", "netns", "exec", hosts_.at(static_cast<std::size_t>(host)),
                             "/usr/bin/env", "-u", "ECOMPASS_LOOPBACK"};
  v.insert(v.end(), argv.begin(), argv.end());
  return v;
}

}  // namespace ecompass::test
