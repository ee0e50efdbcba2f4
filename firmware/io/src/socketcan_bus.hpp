// CanBus on a SocketCAN raw socket (real CAN interfaces, vcan).
//
// Filters run in the kernel (CAN_RAW_FILTER); every error class is enabled
// (CAN_RAW_ERR_FILTER) so controller problems arrive as error frames. The
// kernel does not loop a socket's own frames back to it (CAN_RAW_RECV_OWN_MSGS
// stays off), which matches a CAN node not receiving what it sent.
#pragma once

#include <string>
#include <vector>

#include "armloop/io/can_bus.hpp"
#include "unique_fd.hpp"

namespace armloop::io {

class SocketCanBus final : public CanBus {
 public:
  // Set-up: throws std::runtime_error naming "SocketCAN", the interface and the cause.
  explicit SocketCanBus(const BusConfig& config);

  SendStatus send(const CanFrame& frame) noexcept override;
  ReceiveStatus receive(CanFrame& out) noexcept override;
  bool wait_readable(std::chrono::nanoseconds timeout) noexcept override;
  void set_filters(const std::vector<CanFilter>& filters) override;
  const BusCounters& counters() const noexcept override { return counters_; }
  std::string describe() const override { return name_; }

 private:
  std::string name_;  // "socketcan://IFACE"
  std::string setup_context_;  // "SocketCAN IFACE", for set-up errors
  UniqueFd socket_;
  BusCounters counters_;
  int64_t busy_poll_ns_ = 0;
};

}  // namespace armloop::io
