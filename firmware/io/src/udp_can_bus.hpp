// CanBus over UDP multicast in python-can's udp_multicast format.
//
// One receive socket bound to group:port (shared with every other process
// on the bus through SO_REUSEADDR/SO_REUSEPORT) and one separate send
// socket. Multicast loopback delivers our own datagrams back to us; like a
// CAN controller we drop them, recognised by the send socket's address, so a
// process sees every other process's frames (python-can's included) but
// never its own.
#pragma once

#include <netinet/in.h>

#include <array>
#include <string>
#include <vector>

#include "armloop/io/can_bus.hpp"
#include "unique_fd.hpp"

namespace armloop::io {

class UdpCanBus final : public CanBus {
 public:
  // Set-up: throws std::runtime_error naming "UDP CAN bus", group:port and the cause.
  explicit UdpCanBus(const BusConfig& config);

  SendStatus send(const CanFrame& frame) noexcept override;
  ReceiveStatus receive(CanFrame& out) noexcept override;
  bool wait_readable(std::chrono::nanoseconds timeout) noexcept override;
  void set_filters(const std::vector<CanFilter>& filters) override;
  const BusCounters& counters() const noexcept override { return counters_; }
  std::string describe() const override { return name_; }

 private:
  // python-can reads up to 4096 bytes; a classic CAN datagram is < 200.
  static constexpr size_t kReceiveBufferBytes = 4096;

  bool is_own(const sockaddr_in& source) const noexcept;

  std::string name_;  // "udp://GROUP:PORT"
  UniqueFd rx_;
  UniqueFd tx_;
  sockaddr_in tx_address_{};  // where our own datagrams come from
  std::vector<CanFilter> filters_;
  BusCounters counters_;
  int64_t busy_poll_ns_ = 0;
  std::array<uint8_t, kReceiveBufferBytes> rx_buffer_{};
};

}  // namespace armloop::io
