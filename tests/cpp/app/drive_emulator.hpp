// Emulated ODrives that answer DriveBank::arm() the way real ones do, on
// their own bus endpoint and thread:
//   - every `period`: Get_Encoder_Estimates and a Heartbeat from each drive;
//   - Clear_Errors clears the drive's error, Set_Axis_State is answered at
//     once by a Heartbeat: the new state, or (if told to refuse) an error
//     and IDLE; it can also ignore the request;
//   - optionally a stale error heartbeat just before that answer;
//   - optionally one Sim_Sync with the first cyclic frames, as the lockstep
//     simulator does when it is already running.
// Everything the host sent to the emulated nodes is kept for the test.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <thread>
#include <vector>

#include "app_test_bus.hpp"
#include "armloop/can/odrive_protocol.hpp"

namespace armloop::app::testing {

struct EmulatedDrive {
  uint8_t node_id = 0;
  float pos_rev = 0.0f;    // motor side, reported in every encoder estimate
  float vel_rev_s = 0.0f;
  uint32_t refuse_closed_loop_with = 0;  // != 0: refuse CLOSED_LOOP_CONTROL with this axis_error
  bool ignore_axis_state_requests = false;
  // != 0: a heartbeat queued before Clear_Errors still carries this error and
  // goes out just before the answer to Set_Axis_State.
  uint32_t stale_error_before_answer = 0;
};

class DriveEmulator {
 public:
  DriveEmulator(io::CanBus& bus, std::vector<EmulatedDrive> drives, bool send_sync_first = false,
                uint32_t sync_step = 0, std::chrono::milliseconds period = std::chrono::milliseconds(5))
      : bus_(bus), period_(period), send_sync_first_(send_sync_first), sync_step_(sync_step) {
    for (const EmulatedDrive& d : drives) nodes_.push_back(Node{d, 0, can::AxisState::kIdle});
    thread_ = std::thread([this] { run(); });
  }
  ~DriveEmulator() {
    stop_ = true;
    thread_.join();
  }
  DriveEmulator(const DriveEmulator&) = delete;
  DriveEmulator& operator=(const DriveEmulator&) = delete;

  // What the host sent to an emulated node, in arrival order.
  std::vector<can::Message> received_by(uint8_t node_id) const {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<can::Message> out;
    for (const can::Message& m : received_) {
      if (m.node_id == node_id) out.push_back(m);
    }
    return out;
  }

 private:
  struct Node {
    EmulatedDrive config;
    uint32_t axis_error;
    can::AxisState state;
  };

  void send_heartbeat(const Node& n) {
    bus_.send(can::encode(n.config.node_id, can::Heartbeat{n.axis_error, n.state, 0, false}));
  }

  void send_cyclic() {
    for (const Node& n : nodes_) {
      bus_.send(can::encode(n.config.node_id, can::EncoderEstimates{n.config.pos_rev, n.config.vel_rev_s}));
      send_heartbeat(n);
    }
    if (send_sync_first_) {
      bus_.send(can::encode(can::SimSync{sync_step_}));
      send_sync_first_ = false;
    }
  }

  void handle(const can::Message& msg) {
    for (Node& n : nodes_) {
      if (n.config.node_id != msg.node_id) continue;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        received_.push_back(msg);
      }
      if (msg.kind == can::MessageKind::kClearErrors) n.axis_error = 0;
      if (msg.kind == can::MessageKind::kSetAxisState && !n.config.ignore_axis_state_requests) {
        if (n.config.stale_error_before_answer != 0) {
          bus_.send(can::encode(n.config.node_id, can::Heartbeat{n.config.stale_error_before_answer,
                                                                 can::AxisState::kIdle, 0, false}));
        }
        if (n.config.refuse_closed_loop_with != 0 &&
            msg.set_axis_state.requested_state == can::AxisState::kClosedLoopControl) {
          n.axis_error = n.config.refuse_closed_loop_with;
          n.state = can::AxisState::kIdle;
        } else {
          n.state = msg.set_axis_state.requested_state;
        }
        send_heartbeat(n);  // ODrive reports a state change right away
      }
    }
  }

  void run() {
    auto next_cyclic = Clock::now();
    io::CanFrame frame;
    while (!stop_) {
      if (Clock::now() >= next_cyclic) {
        send_cyclic();
        next_cyclic += period_;
      }
      while (bus_.receive(frame) == io::ReceiveStatus::kFrame) {
        can::Message msg;
        if (can::decode(frame, msg) == can::DecodeStatus::kOk) handle(msg);
      }
      bus_.wait_readable(std::chrono::milliseconds(1));
    }
  }

  io::CanBus& bus_;
  const std::chrono::milliseconds period_;
  bool send_sync_first_;
  const uint32_t sync_step_;
  std::vector<Node> nodes_;
  mutable std::mutex mutex_;
  std::vector<can::Message> received_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace armloop::app::testing
