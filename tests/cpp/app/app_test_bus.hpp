// A private UDP CAN bus for the app tests: the firmware's endpoint and the
// drives' endpoint (the test plays the drives), plus frame helpers.
// Needs multicast on loopback; ARMLOOP_APP_BUS_OR_SKIP skips with the reason.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <exception>
#include <memory>
#include <string>
#include <vector>

#include "armloop/can/odrive_protocol.hpp"
#include "armloop/io/can_bus.hpp"
#include "can_frames.hpp"

namespace armloop::app::testing {

using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;
using armloop::testing::receive_within;

// A multicast group of this process's own (239.P.P.P from the pid, below
// 2^22) on a port no other suite uses, so parallel ctest processes, the
// default bus (43113) and the io/sim suites never see each other's frames.
inline io::BusConfig private_bus_config() {
  const auto pid = static_cast<unsigned>(::getpid());
  io::BusConfig config;
  config.kind = io::BusKind::kUdp;
  config.group = "239." + std::to_string((pid >> 16) & 0xFF) + "." + std::to_string((pid >> 8) & 0xFF) +
                 "." + std::to_string(pid & 0xFF);
  config.port = 43118;
  return config;
}

struct BusPair {
  std::unique_ptr<io::CanBus> firmware;  // the DriveBank's endpoint
  std::unique_ptr<io::CanBus> drives;    // the test's endpoint, playing the drives
  std::string why_not;                   // empty when both work
};

// Opens both endpoints and checks a frame gets across each way.
inline BusPair open_bus_pair() {
  BusPair p;
  try {
    p.firmware = io::open_can_bus(private_bus_config());
    p.drives = io::open_can_bus(private_bus_config());
  } catch (const std::exception& e) {
    p.why_not = std::string("UDP CAN bus unavailable: ") + e.what();
    return p;
  }
  io::CanFrame probe;
  const io::CanFrame ping = can::encode_request(0, can::Cmd::kHeartbeat);
  const bool across = p.drives->send(ping) == io::SendStatus::kOk && receive_within(*p.firmware, probe, 500ms) &&
                      p.firmware->send(ping) == io::SendStatus::kOk && receive_within(*p.drives, probe, 500ms);
  if (!across) {
    p.why_not = "multicast datagrams do not arrive on loopback (no multicast route?); run inside the "
                "test namespace (./armloop test)";
  }
  return p;
}

#define ARMLOOP_APP_BUS_OR_SKIP(pair)                                   \
  ::armloop::app::testing::BusPair pair = ::armloop::app::testing::open_bus_pair(); \
  if (!pair.why_not.empty()) GTEST_SKIP() << pair.why_not

// Receives and decodes frames until `count` have arrived or `timeout` passed.
inline std::vector<can::Message> receive_messages(io::CanBus& bus, size_t count,
                                                  std::chrono::milliseconds timeout = 2000ms) {
  std::vector<can::Message> out;
  const auto deadline = Clock::now() + timeout;
  io::CanFrame frame;
  while (out.size() < count) {
    const auto left = deadline - Clock::now();
    if (left <= 0ns || !receive_within(bus, frame, left)) break;
    can::Message msg;
    if (can::decode(frame, msg) == can::DecodeStatus::kOk) out.push_back(msg);
  }
  return out;
}

}  // namespace armloop::app::testing
