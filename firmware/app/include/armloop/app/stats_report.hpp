// What the firmware reports when a run ends: a JSON file for tools
// (armloop run reads it) and one summary line for people.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "armloop/app/control_loop.hpp"
#include "armloop/app/drive_bank.hpp"
#include "armloop/app/firmware_options.hpp"
#include "armloop/app/ik_server.hpp"
#include "armloop/app/publisher.hpp"
#include "armloop/cartesian/circle_trajectory.hpp"
#include "armloop/core/controller.hpp"
#include "armloop/io/can_bus.hpp"

namespace armloop::app {

struct StatsReport {
  const FirmwareOptions& options;
  const LoopStats& loop;
  const ControllerWorkspace<kJoints>& workspace;
  const DriveBank<kJoints>& drive_bank;
  const io::BusCounters& bus;
  const PublisherCounters& publisher;
  uint64_t telemetry_dropped;
  std::string nn_models;  // the learned nets offered, e.g. "twolink_lstm_f32, twolink_gru_f32"
  bool nn_models_trained = false;
  const IkServer* ik_server = nullptr;  // null: no IK server ran
  std::vector<const cartesian::CircleTrajectory*> cartesian;  // the Cartesian references offered
};

// Throws std::runtime_error if the file can't be written.
void write_stats_json(const std::string& path, const StatsReport& report);
void print_summary(std::FILE* out, const StatsReport& report);

}  // namespace armloop::app
