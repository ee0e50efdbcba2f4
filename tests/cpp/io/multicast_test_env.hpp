// What UDP CAN bus tests need from the machine, and a bus of their own.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>

#include "armloop/io/can_bus.hpp"

namespace armloop::io::test_env {

// The buses send through IP_MULTICAST_IF 127.0.0.1, so what they need is
// multicast on loopback (lo up), checked here without our code: a plain
// socket joins a group on 127.0.0.1. `why_not` says what failed.
inline bool multicast_on_loopback(std::string* why_not) {
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  if (fd < 0) {
    *why_not = std::string("socket: ") + std::strerror(errno);
    return false;
  }
  ip_mreq membership{};
  ::inet_pton(AF_INET, "239.74.163.3", &membership.imr_multiaddr);
  ::inet_pton(AF_INET, "127.0.0.1", &membership.imr_interface);
  const bool ok = ::setsockopt(fd, IPPROTO_IP, IP_ADD_MEMBERSHIP, &membership, sizeof membership) == 0;
  if (!ok) {
    *why_not = std::string("no multicast on loopback (IP_ADD_MEMBERSHIP on 127.0.0.1: ") +
               std::strerror(errno) + "); run inside the test namespace (./armloop test)";
  }
  ::close(fd);
  return ok;
}

// A group of this process's own (239.P.P.P from the pid, which is below
// 2^22), so ctest's parallel test processes, the default bus
// 239.74.163.2 and LCM's 239.255.76.67 never see each other's frames.
inline BusConfig private_bus_config() {
  const auto pid = static_cast<unsigned>(::getpid());
  BusConfig config;
  config.kind = BusKind::kUdp;
  config.group = "239." + std::to_string((pid >> 16) & 0xFF) + "." + std::to_string((pid >> 8) & 0xFF) +
                 "." + std::to_string(pid & 0xFF);
  config.port = 43114;
  return config;
}

}  // namespace armloop::io::test_env
