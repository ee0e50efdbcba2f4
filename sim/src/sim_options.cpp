#include "armloop/sim/sim_options.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "armloop/util/flags.hpp"

namespace armloop::sim {
namespace {

std::string str(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

// Steps of the control rate per period of `hz`; throws unless whole.
int64_t whole_steps(double rate_hz, double hz, const char* flag) {
  const double ratio = rate_hz / hz;
  const double rounded = std::round(ratio);
  if (!(hz > 0.0) || rounded < 1.0 || std::abs(ratio - rounded) > 1e-9 * ratio) {
    throw std::invalid_argument(std::string("--") + flag + " " + str(hz) + ": must be > 0 and divide --rate " +
                                str(rate_hz) + " into a whole number of steps");
  }
  return static_cast<int64_t>(rounded);
}

Vec2 vec2(const std::array<double, 2>& a) { return Vec2(a[0], a[1]); }
bool non_negative(const Vec2& v) { return all_finite(v) && (v.array() >= 0.0).all(); }

}  // namespace

const char* SimOptions::usage() {
  return R"(armloop_sim: the ODE two-link arm behind two emulated ODrive drives (CAN Simple).

  --bus SPEC               udp | udp://GROUP:PORT | socketcan://IFACE   (udp)
  --clock MODE             lockstep (one step per Sim_Sync round trip) | realtime   (lockstep)
  --rate HZ                control / zero-order-hold rate   (1000)
  --physics-dt S           longest ODE substep; a control period takes the fewest
                           equal substeps not longer than this   (0.00025)
  --duration S             simulated seconds after every axis armed (default: no cap)
  --nodes A,B              CAN node ids of the two drives   (0,1)
  --gear A,B               motor turns per joint turn   (1,1)
  --direction A,B          +1/-1 per joint   (1,1)
  --zero-offset A,B        motor turns at joint angle 0   (0,0)
  --q0 RAD,RAD             start pose, held until every axis armed   (-1.5707963,0)
  --dq0 RAD/S,RAD/S        start joint rates   (0,0)
  --friction-viscous A,B   N m s/rad   (2,1)
  --friction-coulomb A,B   N m   (1.5,0.8)
  --disturbance-time S     step disturbance d from this simulated time on (default: none)
  --disturbance A,B        N m, enters as tau - d   (250,100)
  --heartbeat-rate HZ      cyclic Heartbeat   (10)
  --encoder-rate HZ        cyclic Get_Encoder_Estimates   (= --rate)
  --watchdog-timeout S     drive torque watchdog, simulated s; 0 = off   (0.1)
  --drive-torque-limit NM  motor-side |torque| limit of each drive (default: none)
  --lcm-url URL            (udpm://239.255.76.67:7667?ttl=0)
  --truth-decimation N     publish ARMLOOP_SIM_TRUTH every N steps; 0 = off   (10)
  --truth-csv PATH         one row per control step:
                           step,t,q1,q2,dq1,dq2,tau1,tau2,fric1,fric2,dist1,dist2,state1,state2,err1,err2
  --stats-json PATH        counters at exit
  --inject SPEC            repeatable: silence@T:J | nan@T:J[:COUNT] | axis-error@T:J | malformed@T
                           (T simulated s, J joint index 0/1)
  --idle-exit S            exit when no host frame arrived for S wall seconds; 0 = never   (5)
  --max-speed X            lockstep: at most X simulated s per wall s; 0 = unlimited   (0)
  --help                   this text

The run ends at --duration, when every axis was armed and the host has set
each one IDLE again (an e-stopped or faulted axis does not end it), at
--idle-exit, or on SIGINT/SIGTERM. Exit status: 0 normal end, 2 bad flags,
1 set-up error, 3 --idle-exit (the host went silent).
)";
}

SimOptions SimOptions::parse(int argc, char** argv) {
  util::Flags flags(argc, argv);
  SimOptions o;
  o.bus = io::parse_bus_spec(flags.text("bus", "udp"));

  o.clock = util::parse_clock_mode(flags.text("clock", "lockstep"));
  if (o.clock == ClockMode::kLockstep) o.bus.busy_poll_ns = io::kLockstepBusyPollNs;
  o.rate_hz = flags.number("rate", o.rate_hz);
  if (!(o.rate_hz >= 10.0 && o.rate_hz <= 20000.0)) {
    throw std::invalid_argument("--rate " + str(o.rate_hz) + ": expected 10..20000 Hz");
  }
  o.arm.physics_dt = flags.number("physics-dt", o.arm.physics_dt);
  if (!(o.arm.physics_dt > 0.0 && o.arm.physics_dt <= TwoLinkOdeConfig::kMaxPhysicsDt)) {
    throw std::invalid_argument("--physics-dt " + str(o.arm.physics_dt) + ": expected (0, " +
                                str(TwoLinkOdeConfig::kMaxPhysicsDt) + "] s");
  }
  if (flags.has("duration")) {
    o.duration_s = flags.number("duration", 0.0);
    if (!(o.duration_s > 0.0 && std::isfinite(o.duration_s))) {
      throw std::invalid_argument("--duration " + str(o.duration_s) + ": must be > 0");
    }
  }

  const auto nodes = flags.numbers<kJoints>("nodes", {0, 1});
  const auto gear = flags.numbers<kJoints>("gear", {1, 1});
  const auto direction = flags.numbers<kJoints>("direction", {1, 1});
  const auto zero = flags.numbers<kJoints>("zero-offset", {0, 0});
  const double torque_limit =
      flags.number("drive-torque-limit", std::numeric_limits<double>::infinity());
  if (!(torque_limit > 0.0)) {
    throw std::invalid_argument("--drive-torque-limit " + str(torque_limit) + ": must be > 0");
  }
  const double watchdog = flags.number("watchdog-timeout", 0.1);
  if (!(watchdog >= 0.0 && std::isfinite(watchdog))) {
    throw std::invalid_argument("--watchdog-timeout " + str(watchdog) + ": must be >= 0 (0 = off)");
  }
  for (int j = 0; j < kJoints; ++j) {
    if (nodes[j] < 0 || nodes[j] > can::kMaxNodeId || nodes[j] != std::floor(nodes[j])) {
      throw std::invalid_argument("--nodes: node ids are integers 0..63, got " + str(nodes[j]));
    }
    if (direction[j] != 1.0 && direction[j] != -1.0) {
      throw std::invalid_argument("--direction: expected +1 or -1 per joint, got " + str(direction[j]));
    }
    OdriveAxisConfig& d = o.drives[j];
    d.node_id = static_cast<uint8_t>(nodes[j]);
    d.mapping = can::DriveMapping{gear[j], static_cast<int>(direction[j]), zero[j]};
    try {
      d.mapping.validate();
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("--gear/--zero-offset, joint " + std::to_string(j) + ": " + e.what());
    }
    d.torque_limit_nm = torque_limit;
    d.watchdog_timeout_s = watchdog;
  }

  o.q0 = vec2(flags.numbers<kJoints>("q0", {o.q0(0), o.q0(1)}));
  o.dq0 = vec2(flags.numbers<kJoints>("dq0", {0, 0}));
  if (!all_finite(o.q0) || !all_finite(o.dq0)) {
    throw std::invalid_argument("--q0/--dq0: values must be finite");
  }
  o.arm.friction.viscous = vec2(flags.numbers<kJoints>("friction-viscous", {2.0, 1.0}));
  o.arm.friction.coulomb = vec2(flags.numbers<kJoints>("friction-coulomb", {1.5, 0.8}));
  if (!non_negative(o.arm.friction.viscous)) {
    throw std::invalid_argument("--friction-viscous: values must be finite and >= 0");
  }
  if (!non_negative(o.arm.friction.coulomb)) {
    throw std::invalid_argument("--friction-coulomb: values must be finite and >= 0");
  }
  if (flags.has("disturbance-time")) {
    o.arm.disturbance.enabled = true;
    o.arm.disturbance.start_time_s = flags.number("disturbance-time", 0.0);
    if (!(o.arm.disturbance.start_time_s >= 0.0 && std::isfinite(o.arm.disturbance.start_time_s))) {
      throw std::invalid_argument("--disturbance-time " + str(o.arm.disturbance.start_time_s) +
                                  ": must be >= 0");
    }
  }
  o.arm.disturbance.torque = vec2(flags.numbers<kJoints>("disturbance", {250.0, 100.0}));
  if (!all_finite(o.arm.disturbance.torque)) {
    throw std::invalid_argument("--disturbance: values must be finite");
  }

  o.heartbeat_rate_hz = flags.number("heartbeat-rate", o.heartbeat_rate_hz);
  o.encoder_rate_hz = flags.number("encoder-rate", o.rate_hz);

  o.lcm_url = flags.text("lcm-url", o.lcm_url);
  const long decimation = flags.integer("truth-decimation", o.truth_decimation);
  if (decimation < 0 || decimation > 1000000) {
    throw std::invalid_argument("--truth-decimation " + std::to_string(decimation) + ": expected 0..1000000");
  }
  o.truth_decimation = static_cast<int>(decimation);
  o.truth_csv_path = flags.text("truth-csv", "");
  o.stats_json_path = flags.text("stats-json", "");
  for (const std::string& spec : flags.all("inject")) {
    o.injections.push_back(parse_injection(spec, kJoints));
  }
  std::stable_sort(o.injections.begin(), o.injections.end(),
                   [](const Injection& a, const Injection& b) { return a.time_s < b.time_s; });
  o.idle_exit_s = flags.number("idle-exit", o.idle_exit_s);
  o.max_speed = flags.number("max-speed", o.max_speed);
  if (!(o.max_speed >= 0.0) || !std::isfinite(o.max_speed)) {
    throw std::invalid_argument("--max-speed " + str(o.max_speed) + ": must be >= 0 (0 = unlimited)");
  }
  if (!(o.idle_exit_s >= 0.0 && std::isfinite(o.idle_exit_s))) {
    throw std::invalid_argument("--idle-exit " + str(o.idle_exit_s) + ": must be >= 0 (0 = never)");
  }
  flags.reject_unknown();
  o.validate();
  return o;
}

void SimOptions::validate() const {
  steps_per_heartbeat();
  steps_per_encoder();
  arm.validate();
  for (const OdriveAxisConfig& d : drives) d.validate();
  if (drives[0].node_id == drives[1].node_id) {
    throw std::invalid_argument("--nodes: the two drives need different node ids, got " +
                                std::to_string(drives[0].node_id) + " twice");
  }
  const uint8_t sync_node = can::node_of(can::kSimSyncId);
  if (clock == ClockMode::kLockstep) {
    for (const OdriveAxisConfig& d : drives) {
      if (d.node_id == sync_node) {
        throw std::invalid_argument("--nodes: node id " + std::to_string(sync_node) +
                                    " is taken by Sim_Sync (id 0x080) in lockstep");
      }
    }
  }
  if (!std::is_sorted(injections.begin(), injections.end(),
                      [](const Injection& a, const Injection& b) { return a.time_s < b.time_s; })) {
    throw std::invalid_argument("SimOptions.injections: must be sorted by time");
  }
}

std::array<OdriveAxisConfig, kJoints> SimOptions::default_drives() {
  std::array<OdriveAxisConfig, kJoints> drives;
  for (int j = 0; j < kJoints; ++j) drives[j].node_id = static_cast<uint8_t>(j);
  return drives;
}

int64_t SimOptions::steps_per_heartbeat() const {
  return whole_steps(rate_hz, heartbeat_rate_hz, "heartbeat-rate");
}

int64_t SimOptions::steps_per_encoder() const {
  return whole_steps(rate_hz, encoder_rate_hz, "encoder-rate");
}

int64_t SimOptions::max_steps() const {
  if (!std::isfinite(duration_s)) return std::numeric_limits<int64_t>::max();
  return std::llround(duration_s * rate_hz);
}

}  // namespace armloop::sim
