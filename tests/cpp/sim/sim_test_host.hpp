// A trivial CAN host for the simulator engine tests: it arms the drives,
// answers every Sim_Sync with torques and logs every frame it receives,
// attributed to the lockstep step it belongs to. Also runs a SimEngine on a
// thread of its own and gives each test a private multicast bus.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <exception>
#include <fstream>
#include <functional>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "armloop/can/odrive_protocol.hpp"
#include "armloop/io/can_bus.hpp"
#include "armloop/sim/sim_engine.hpp"
#include "armloop/sim/sim_options.hpp"

namespace armloop::sim::testing {

using Clock = std::chrono::steady_clock;

// A multicast group of this process's own (239.P.P.P from the pid), so
// ctest's parallel test processes never see each other's frames.
inline io::BusConfig private_bus_config() {
  const auto pid = static_cast<unsigned>(::getpid());
  io::BusConfig config;
  config.kind = io::BusKind::kUdp;
  config.group = "239." + std::to_string((pid >> 16) & 0xFF) + "." + std::to_string((pid >> 8) & 0xFF) + "." +
                 std::to_string(pid & 0xFF);
  config.port = 43116;
  return config;
}

// Opens the sim's and the host's endpoints and checks a frame gets across;
// empty `why_not` on success.
struct BusPair {
  std::unique_ptr<io::CanBus> sim;
  std::unique_ptr<io::CanBus> host;
  std::string why_not;
};

inline BusPair open_bus_pair() {
  BusPair p;
  try {
    p.sim = io::open_can_bus(private_bus_config());
    p.host = io::open_can_bus(private_bus_config());
  } catch (const std::exception& e) {
    p.why_not = std::string("UDP CAN bus unavailable: ") + e.what();
    return p;
  }
  p.host->send(can::encode_request(0, can::Cmd::kHeartbeat));
  io::CanFrame frame;
  const auto deadline = Clock::now() + std::chrono::milliseconds(500);
  while (Clock::now() < deadline) {
    if (p.sim->receive(frame) == io::ReceiveStatus::kFrame) return p;
    p.sim->wait_readable(std::chrono::milliseconds(10));
  }
  p.why_not = "multicast datagrams do not arrive on loopback (no multicast route?); run inside the "
              "test namespace (./armloop test)";
  return p;
}

#define ARMLOOP_OPEN_BUS_OR_SKIP(pair)                      \
  BusPair pair = open_bus_pair();                           \
  if (!pair.why_not.empty()) GTEST_SKIP() << pair.why_not

// Runs the engine on its own thread (built there: ODE's per-thread data).
class EngineThread {
 public:
  EngineThread(const SimOptions& options, io::CanBus& bus)
      : thread_([this, options, &bus] {
          try {
            SimEngine engine(options, bus);
            stats_ = engine.run(stop_);
          } catch (...) {
            error_ = std::current_exception();
          }
          done_ = true;
        }) {}
  ~EngineThread() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }
  bool done() const { return done_; }
  void request_stop() { stop_ = true; }
  // Waits for the run to end (at most `timeout`); rethrows what the engine threw.
  SimStats join(std::chrono::seconds timeout = std::chrono::seconds(20)) {
    const auto deadline = Clock::now() + timeout;
    while (!done_ && Clock::now() < deadline) std::this_thread::sleep_for(std::chrono::milliseconds(2));
    if (!done_) {
      ADD_FAILURE() << "the engine did not end within " << timeout.count() << " s";
      stop_ = true;
    }
    thread_.join();
    if (error_) std::rethrow_exception(error_);
    return stats_;
  }

 private:
  std::atomic<bool> stop_{false};
  std::atomic<bool> done_{false};
  SimStats stats_;
  std::exception_ptr error_;
  std::thread thread_;
};

struct Received {
  int64_t step;  // the lockstep step: frames before Sim_Sync k belong to step k
  can::DecodeStatus status;
  can::Message msg;
  io::CanFrame frame;
};

class TestHost {
 public:
  TestHost(io::CanBus& bus, const SimOptions& options) : bus_(bus), options_(options) {}

  void send(const io::CanFrame& frame) { ASSERT_EQ(bus_.send(frame), io::SendStatus::kOk); }
  uint8_t node(int joint) const { return options_.drives[joint].node_id; }

  // Clears errors, selects torque mode, requests CLOSED_LOOP on both drives
  // and waits until both heartbeats confirm it.
  void arm() {
    for (int j = 0; j < kJoints; ++j) {
      send(can::encode(node(j), can::ClearErrors{}));
      send(can::encode(node(j), can::SetControllerMode{can::ControlMode::kTorque, can::InputMode::kPassthrough}));
      send(can::encode(node(j), can::SetAxisState{can::AxisState::kClosedLoopControl}));
    }
    const bool armed = pump_until([&] {
      return last_heartbeat_state(0) == can::AxisState::kClosedLoopControl &&
             last_heartbeat_state(1) == can::AxisState::kClosedLoopControl;
    });
    ASSERT_TRUE(armed) << "drives did not confirm CLOSED_LOOP_CONTROL";
  }

  // Receives until a Sim_Sync arrives; returns its step, or -1 on timeout.
  int64_t wait_sync(std::chrono::milliseconds timeout = std::chrono::milliseconds(2000)) {
    const size_t syncs = sync_steps.size();
    pump_until([&] { return sync_steps.size() > syncs; }, timeout);
    return sync_steps.size() > syncs ? sync_steps.back() : -1;
  }

  // Receives everything that arrives within `duration`.
  void listen(std::chrono::milliseconds duration) {
    pump_until([] { return false; }, duration);
  }

  // Joint-side torques, converted like the firmware does.
  void send_torques(const Vec2& tau_joint) {
    for (int j = 0; j < kJoints; ++j) {
      const auto motor = static_cast<float>(options_.drives[j].mapping.motor_torque_nm(tau_joint(j)));
      send(can::encode(node(j), can::SetInputTorque{motor}));
    }
  }

  // Latest valid encoder estimate of joint j in joint units.
  Vec2 measured_q() const { return q_; }

  can::AxisState last_heartbeat_state(int joint) const { return heartbeat_state_[joint]; }

  // Frames of `kind` from `joint`'s node, in arrival order.
  std::vector<Received> from(int joint, can::MessageKind kind) const {
    std::vector<Received> out;
    for (const Received& r : log) {
      if (r.status == can::DecodeStatus::kOk && r.msg.kind == kind && r.msg.node_id == node(joint)) {
        out.push_back(r);
      }
    }
    return out;
  }

  std::vector<Received> log;
  std::vector<int64_t> sync_steps;

 private:
  bool pump_until(const std::function<bool()>& done,
                  std::chrono::milliseconds timeout = std::chrono::milliseconds(5000)) {
    const auto deadline = Clock::now() + timeout;
    io::CanFrame frame;
    while (!done()) {
      if (Clock::now() > deadline) return false;
      if (bus_.receive(frame) == io::ReceiveStatus::kFrame) {
        record(frame);
      } else {
        bus_.wait_readable(std::chrono::milliseconds(5));
      }
    }
    return true;
  }

  void record(const io::CanFrame& frame) {
    Received r{static_cast<int64_t>(sync_steps.size()), can::DecodeStatus::kOk, {}, frame};
    r.status = can::decode(frame, r.msg);
    log.push_back(r);
    if (r.status != can::DecodeStatus::kOk) return;
    if (r.msg.kind == can::MessageKind::kSimSync) {
      sync_steps.push_back(r.msg.sim_sync.step);
      return;
    }
    for (int j = 0; j < kJoints; ++j) {
      if (r.msg.node_id != node(j)) continue;
      if (r.msg.kind == can::MessageKind::kHeartbeat) heartbeat_state_[j] = r.msg.heartbeat.axis_state;
      if (r.msg.kind == can::MessageKind::kEncoderEstimates && std::isfinite(r.msg.encoder.pos_rev)) {
        q_(j) = options_.drives[j].mapping.joint_position_rad(r.msg.encoder.pos_rev);
      }
    }
  }

  io::CanBus& bus_;
  SimOptions options_;
  Vec2 q_ = Vec2::Zero();
  std::array<can::AxisState, kJoints> heartbeat_state_{can::AxisState::kUndefined, can::AxisState::kUndefined};
};

// The truth CSV, as numbers (header dropped).
inline std::vector<std::vector<double>> read_csv(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  std::vector<std::vector<double>> rows;
  while (std::getline(in, line)) {
    std::vector<double> row;
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) row.push_back(std::stod(cell));
    rows.push_back(row);
  }
  return rows;
}

// CSV columns.
enum Col { kStep, kT, kQ1, kQ2, kDq1, kDq2, kTau1, kTau2, kFric1, kFric2, kDist1, kDist2, kState1, kState2, kErr1, kErr2 };

}  // namespace armloop::sim::testing
