// What a simulator run did, for --stats-json and the summary line.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "armloop/can/odrive_protocol.hpp"
#include "armloop/io/can_bus.hpp"
#include "armloop/sim/odrive_axis.hpp"
#include "armloop/sim/sim_options.hpp"

namespace armloop::sim {

enum class EndReason : uint8_t {
  kDuration,       // --duration reached
  kHostIdle,       // every axis was armed and the host set each one IDLE: it ended the run
  kIdleExit,       // no host frame for --idle-exit wall seconds
  kStopRequested,  // SIGINT / SIGTERM (or the embedding program asked)
};
const char* to_string(EndReason reason) noexcept;

// Frames by decoded kind. Received counts include the sim's own frames when
// the bus loops them back (UDP multicast may).
struct FrameCounters {
  static constexpr int kKinds = static_cast<int>(can::MessageKind::kRequest) + 1;
  static constexpr int kStatuses = static_cast<int>(can::DecodeStatus::kBadValue) + 1;

  std::array<uint64_t, kKinds> tx{};          // by can::MessageKind
  std::array<uint64_t, kKinds> rx{};          // by can::MessageKind
  std::array<uint64_t, kStatuses> rx_rejected{};  // by can::DecodeStatus (kOk stays 0)
  uint64_t tx_malformed = 0;  // injected frames that decode as not-ok, by design
  uint64_t tx_failed = 0;     // sends the bus refused
  uint64_t rx_io_errors = 0;
  uint64_t outbox_overflow = 0;
};

struct AxisReport {
  uint8_t node_id = 0;
  can::AxisState state = can::AxisState::kUndefined;
  uint32_t active_errors = 0;
  uint32_t disarm_reason = 0;
  AxisCounters counters;
};

struct SimStats {
  EndReason end_reason = EndReason::kStopRequested;
  ClockMode clock = ClockMode::kLockstep;
  int64_t steps = 0;              // control steps integrated
  double sim_time_s = 0.0;
  double wall_time_s = 0.0;       // the whole run() call, waiting for the host to arm included
  double run_wall_time_s = 0.0;   // since every axis armed
  double realtime_factor = 0.0;   // sim_time_s / run_wall_time_s
  uint64_t deadline_misses = 0;   // realtime: steps that ended after their period
  uint64_t truth_published = 0;   // ARMLOOP_SIM_TRUTH messages
  FrameCounters frames;
  io::BusCounters bus;
  std::array<AxisReport, kJoints> axes;
};

// Writes `stats` as one JSON object. Throws std::runtime_error naming the path.
void write_stats_json(const std::string& path, const SimStats& stats);

// One line for stderr, e.g. "armloop_sim: lockstep run ended (host_idle): ...".
std::string summary_line(const SimStats& stats);

}  // namespace armloop::sim
