// LCM for the publisher tests: a URL of this process's own and a check that
// messages really get across (skip with the reason when they do not).
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <lcm/lcm-cpp.hpp>
#include <string>
#include <thread>

namespace armloop::app::testing {

// LCM's group on a port of this process's own: below the ephemeral range,
// away from LCM's default 7667 and the sim suite's 7700..7899, and distinct
// for processes that ctest starts side by side (nearby pids).
inline std::string private_lcm_url() {
  const int port = 10000 + static_cast<int>(::getpid() % 20000);
  return "udpm://239.255.76.67:" + std::to_string(port) + "?ttl=0";
}

// Why LCM can't carry messages here, or "" when it can.
inline std::string lcm_unavailable(const std::string& url) {
  lcm::LCM lcm(url);
  if (!lcm.good()) return "LCM cannot be created here (no multicast route?): " + url;
  int received = 0;
  lcm.subscribeFunction(
      "ARMLOOP_TEST_PROBE", +[](const lcm::ReceiveBuffer*, const std::string&, int* n) { ++*n; }, &received);
  const uint8_t byte = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(1000);
  lcm.publish("ARMLOOP_TEST_PROBE", &byte, 1);
  while (received == 0 && std::chrono::steady_clock::now() < deadline) lcm.handleTimeout(10);
  if (received == 0) return "LCM messages do not arrive on loopback (no multicast route?): " + url;
  return "";
}

// Calls `lcm.handleTimeout` until `done()` or the timeout; returns done().
inline bool handle_until(lcm::LCM& lcm, const std::function<bool()>& done,
                         std::chrono::milliseconds timeout = std::chrono::milliseconds(3000)) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!done() && std::chrono::steady_clock::now() < deadline) lcm.handleTimeout(5);
  return done();
}

// Waits (polling every millisecond) until `done()` or the timeout; returns done().
inline bool wait_until(const std::function<bool()>& done,
                       std::chrono::milliseconds timeout = std::chrono::milliseconds(3000)) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!done() && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return done();
}

}  // namespace armloop::app::testing
