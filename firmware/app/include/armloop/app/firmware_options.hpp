// Everything the control binary can be told on its command line, parsed and
// validated at set-up (throws std::invalid_argument naming the flag).
#pragma once

#include <array>
#include <string>
#include <vector>

#include "armloop/app/control_loop.hpp"
#include "armloop/app/drive_bank.hpp"
#include "armloop/app/publisher.hpp"
#include "armloop/core/controller.hpp"
#include "armloop/io/can_bus.hpp"
#include "armloop/learned/model_registry.hpp"

namespace armloop::app {

inline constexpr int kJoints = 2;  // the two-link arm

struct FirmwareOptions {
  io::BusConfig bus;
  LoopConfig loop;
  double duration_s = 10.0;
  std::array<DriveConfig, kJoints> drives;
  ControllerKind controller_kind = ControllerKind::kAsmc;  // --controller (controller_name gives it back)
  learned::Precision precision = learned::Precision::kF32;  // of the learned nets
  NetInput nn_input = NetInput::kMeasuredReference;
  std::vector<std::string> trajectories{"sines:1"};  // the first is selected
  std::array<double, kJoints> tau_max{};  // N m; default twolink_default_tau_max()
  int encoder_stale_ticks = 3;
  double heartbeat_timeout_s = 0.25;
  double tracking_limit_rad = 0.35;
  bool autostart = true;
  double arm_timeout_s = 5.0;
  PublisherConfig publisher;
  std::string stats_json;
  size_t telemetry_capacity = 0;  // 0: enough for the whole run (capped)
  int sched_fifo_priority = 0;    // 0: normal scheduling
  bool mlockall = false;
  int cpu = -1;                   // -1: no affinity

  static FirmwareOptions parse(int argc, char** argv);
  static const char* usage();
};

// --controller names <-> ControllerKind. parse_controller throws
// std::invalid_argument naming the value and every choice.
ControllerKind parse_controller(const std::string& name);
const char* controller_name(ControllerKind kind) noexcept;
// --nn-input: "measured" | "desired".
NetInput parse_nn_input(const std::string& name);
const char* nn_input_name(NetInput input) noexcept;

}  // namespace armloop::app
