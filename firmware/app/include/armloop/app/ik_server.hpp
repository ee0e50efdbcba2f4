// The firmware's IK server: answers armloop_msgs::ik_request_t on
// ARMLOOP_IK_REQUEST with one armloop_msgs::ik_result_t on ARMLOOP_IK_RESULT
// per request, for the arms tsai7 (seed network when this build has one)
// and twolink (docs/ik_lcm.md).
//
// It runs on its own thread with its own lcm::LCM, beside the publisher's,
// never in the fixed-rate tick: a solve's time is bounded but not small
// next to a 1 ms period (up to (1 + restarts) x iterations FK + Jacobian
// evaluations, tens of microseconds for tsai7 at the worst), requests
// arrive whenever a client sends them, and the tick must not wait on a
// socket or carry a variable load. The loop's own IK (the Cartesian
// reference) is the warm-started, bounded one of
// armloop/cartesian/circle_trajectory.hpp.
//
// Every request gets an answer: bytes that don't decode, an unknown arm, a
// non-finite target or seed, a seed whose n_joints is not the arm's get
// STATUS_INVALID_INPUT, with the request id when the bytes carry one
// (ik_result_t.request_id_known), and count in IkServerCounters.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>

namespace lcm {
class LCM;
class ReceiveBuffer;
}  // namespace lcm

namespace armloop_msgs {
class ik_result_t;
}  // namespace armloop_msgs

namespace armloop::app {

inline constexpr const char* kIkRequestChannel = "ARMLOOP_IK_REQUEST";
inline constexpr const char* kIkResultChannel = "ARMLOOP_IK_RESULT";

struct IkServerCounters {
  std::atomic<uint64_t> requests{0};       // everything received on the request channel
  std::atomic<uint64_t> converged{0};
  std::atomic<uint64_t> not_converged{0};
  std::atomic<uint64_t> unreachable{0};
  std::atomic<uint64_t> invalid{0};        // answered STATUS_INVALID_INPUT (undecodable included)
  std::atomic<uint64_t> undecodable{0};    // bytes that are not an ik_request_t
  std::atomic<uint64_t> max_solve_ns{0};
};

class IkServer {
 public:
  // Set-up: builds both arms' models and workspaces (the tsai7 seed net
  // when `use_seed_net` and the build has one) and opens LCM at lcm_url.
  // Throws std::runtime_error / std::invalid_argument.
  IkServer(const std::string& lcm_url, bool use_seed_net = true);
  ~IkServer();

  void start();  // the IK thread; throws std::logic_error when already started
  void stop();   // joins it; a no-op when not started

  // The whole answer to one request's bytes, without LCM (tests use it):
  // fills `out` (utime left 0) and updates the counters.
  void answer(const void* data, std::size_t size, armloop_msgs::ik_result_t& out);

  const IkServerCounters& counters() const noexcept { return counters_; }
  // "tsai7_ik_f32" or "none": what seeds tsai7 when a request has no seed.
  const char* tsai7_seed_name() const noexcept;

 private:
  struct Arms;  // both IK models and their workspaces (ik_server.cpp)
  void run();
  void on_request(const lcm::ReceiveBuffer* rbuf);

  std::unique_ptr<Arms> arms_;
  std::unique_ptr<lcm::LCM> lcm_;
  std::atomic<bool> running_{false};
  std::thread thread_;
  IkServerCounters counters_;
};

}  // namespace armloop::app
