// A CanBus with nothing attached: every send fails (kIoError, counted) and
// nothing is ever received. For DriveBank tests that feed frames straight
// to consume() and need no network; it also lets them prove that consume()
// never sends and that refused sends are counted.
#pragma once

#include <chrono>
#include <string>
#include <vector>

#include "armloop/io/can_bus.hpp"

namespace armloop::app::testing {

class DisconnectedBus final : public io::CanBus {
 public:
  io::SendStatus send(const io::CanFrame&) noexcept override {
    ++counters_.tx_failed;
    return io::SendStatus::kIoError;
  }
  io::ReceiveStatus receive(io::CanFrame&) noexcept override { return io::ReceiveStatus::kEmpty; }
  bool wait_readable(std::chrono::nanoseconds) noexcept override { return false; }
  void set_filters(const std::vector<io::CanFilter>&) override {}
  const io::BusCounters& counters() const noexcept override { return counters_; }
  std::string describe() const override { return "disconnected"; }

 private:
  io::BusCounters counters_;
};

}  // namespace armloop::app::testing
