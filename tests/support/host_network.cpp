#include "host_network.hpp"

#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>

#include "process.hpp"

namespace ecompass::test {
namespace {
bool sh(const std::string& command) {
  return std::system((command + " >/dev/null 2>&1").c_str()) == 0;
}

// Deletes ec-<pid>-* namespaces whose process is gone.
void remove_stale_namespaces() {
  FILE* list = ::popen("ip netns list 2>/dev/null", "r");
  if (list == nullptr) return;
  std::vector<std::string> stale;
  char line[256];
  while (std::fgets(line, sizeof line, list) != nullptr) {
    std::string name(line);
    name = name.substr(0, name.find_first_of(" \n"));
    if (name.rfind("ec-", 0) != 0) continue;
    const long pid = std::strtol(name.c_str() + 3, nullptr, 10);
    if (pid > 0 && ::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH) stale.push_back(name);
  }
  ::pclose(list);
  for (const auto& name : stale) sh("ip netns delete " + name);
}
}  // namespace

bool HostNetwork::available(std::string& why_not) {
  if (::geteuid() != 0) {
    why_not = "needs root to create network namespaces";
    return false;
  }
  if (!have_program("ip")) {
    why_not = "the ip tool (Debian package iproute2) is not installed";
    return false;
  }
  return true;
}

bool HostNetwork::run(const std::string& command) {
  if (!error_.empty()) return false;
  if (!sh(command)) error_ = "failed: " + command;
  return error_.empty();
}

HostNetwork::HostNetwork(int hosts) {
  remove_stale_namespaces();
  std::random_device rd;
  const std::string tag = "ec-" + std::to_string(::getpid()) + "-" + std::to_string(rd() % 100000);
  hub_ = tag + "-hub";
  run("ip netns add " + hub_);
  run("ip -n " + hub_ + " link add br0 mtu 65535 type bridge");
  // Multicast (SPDP discovery) must reach every port, not only those that joined by IGMP.
  run("ip -n " + hub_ + " link set br0 type bridge mcast_snooping 0");
  run("ip -n " + hub_ + " link set br0 up");
  for (int i = 0; i < hosts && ok(); ++i) {
    const std::string ns = tag + "-h" + std::to_string(i);
    const std::string port = this->port(i);
    if (run("ip netns add " + ns)) hosts_.push_back(ns);
    run("ip -n " + hub_ + " link add " + port + " mtu 65535 type veth peer name " + kInterface +
        " mtu 65535 netns " + ns);
    run("ip -n " + hub_ + " link set " + port + " master br0");
    run("ip -n " + hub_ + " link set " + port + " up");
    run("ip -n " + ns + " addr add " + address(i) + "/24 dev " + kInterface);
    run("ip -n " + ns + " link set " + kInterface + " up");
    run("ip -n " + ns + " link set lo up");
  }
}

HostNetwork::~HostNetwork() {
  for (const auto& ns : hosts_) sh("ip netns delete " + ns);
  sh("ip netns delete " + hub_);
}

bool HostNetwork::nftables_available(std::string& why_not) {
  if (!available(why_not)) return false;
  if (!have_program("nft")) {
    why_not = "the nft tool (Debian package nftables) is not installed";
    return false;
  }
  return true;
}

bool HostNetwork::drop_multicast() {
  const std::string nft = "ip netns exec " + hub_ + " nft ";
  run(nft + "add table bridge ecompass");
  run(nft + "add chain bridge ecompass forward '{ type filter hook forward priority 0; }'");
  return run(nft + "add rule bridge ecompass forward ip daddr 224.0.0.0/4 counter drop");
}

long HostNetwork::multicast_dropped() const {
  const std::string command =
      "ip netns exec " + hub_ + " nft list chain bridge ecompass forward 2>/dev/null";
  FILE* out = ::popen(command.c_str(), "r");
  if (out == nullptr) return -1;
  long packets = -1;
  char line[512];
  while (std::fgets(line, sizeof line, out) != nullptr) {
    const char* at = std::strstr(line, "counter packets ");
    if (at != nullptr) packets = std::strtol(at + std::strlen("counter packets "), nullptr, 10);
  }
  ::pclose(out);
  return packets;
}

bool HostNetwork::cut_link(int host) {
  return run("ip -n " + hub_ + " link set " + port(host) + " down");
}

bool HostNetwork::restore_link(int host) {
  return run("ip -n " + hub_ + " link set " + port(host) + " up");
}

std::vector<std::string> HostNetwork::on(int host, std::vector<std::string> argv) const {
  std::vector<std::string> v{"/usr/bin/env",
                             "ip",
                             "netns",
                             "exec",
                             hosts_.at(static_cast<std::size_t>(host)),
                             "/usr/bin/env",
                             "-u",
                             "ECOMPASS_LOOPBACK"};
  v.insert(v.end(), argv.begin(), argv.end());
  return v;
}

}  // namespace ecompass::test
