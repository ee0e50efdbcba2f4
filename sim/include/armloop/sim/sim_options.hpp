// Everything armloop_sim can be told on its command line, parsed and
// validated at set-up (throws std::invalid_argument naming the flag and the
// bad value). The flags are the contract with the Python orchestrator and the
// firmware: see usage().
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "armloop/io/can_bus.hpp"
#include "armloop/sim/fault_injection.hpp"
#include "armloop/sim/odrive_axis.hpp"
#include "armloop/sim/twolink_ode.hpp"
#include "armloop/util/clock_mode.hpp"

namespace armloop::sim {

inline constexpr int kJoints = TwoLinkOde::kJoints;

using util::ClockMode;

struct SimOptions {
  io::BusConfig bus;
  ClockMode clock = ClockMode::kLockstep;
  double rate_hz = 1000.0;  // control (zero-order hold) rate
  // physics_dt, friction and the disturbance live in the arm's config.
  TwoLinkOdeConfig arm;
  // Simulated seconds after the run starts (every axis armed); infinite: no cap.
  double duration_s = std::numeric_limits<double>::infinity();
  std::array<OdriveAxisConfig, kJoints> drives = default_drives();  // nodes 0 and 1
  Vec2 q0 = Vec2(-1.5707963, 0.0);  // rad: hanging straight down
  Vec2 dq0 = Vec2::Zero();
  double heartbeat_rate_hz = 10.0;
  double encoder_rate_hz = 1000.0;  // parse() defaults it to rate_hz
  // Wall seconds without a host frame before giving up; 0: wait forever.
  double idle_exit_s = 5.0;
  // Lockstep only: at most this many simulated seconds per wall second
  // (0 = as fast as the host closes the loop). A bus logger written in
  // Python keeps up with ~2x real time, not with the ~18x of a free run.
  double max_speed = 0.0;
  std::string lcm_url = "udpm://239.255.76.67:7667?ttl=0";
  int truth_decimation = 10;  // publish ARMLOOP_SIM_TRUTH every N steps; 0: never
  std::string truth_csv_path;  // empty: none
  std::string stats_json_path; // empty: none
  std::vector<Injection> injections;  // sorted by time

  static SimOptions parse(int argc, char** argv);
  static const char* usage();
  static std::array<OdriveAxisConfig, kJoints> default_drives();

  double control_dt() const { return 1.0 / rate_hz; }
  // Control steps between two cyclic frames (validated to be whole numbers).
  int64_t steps_per_heartbeat() const;
  int64_t steps_per_encoder() const;
  // The run's step budget; INT64_MAX without --duration.
  int64_t max_steps() const;

  // Cross-field checks parse() runs; also for options built in code (tests).
  void validate() const;
};

}  // namespace armloop::sim
