#include "armloop/app/firmware_options.hpp"

#include <cmath>
#include <stdexcept>

#include "armloop/core/twolink_defaults.hpp"
#include "armloop/util/flags.hpp"

namespace armloop::app {
namespace {

struct ControllerChoice {
  const char* name;
  ControllerKind kind;
};
constexpr ControllerChoice kControllers[] = {
    {"none", ControllerKind::kNone},          {"asmc", ControllerKind::kAsmc},
    {"lstm", ControllerKind::kLstm},          {"gru", ControllerKind::kGru},
    {"lstm+asmc", ControllerKind::kLstmAsmc}, {"gru+asmc", ControllerKind::kGruAsmc},
};

}  // namespace

ControllerKind parse_controller(const std::string& name) {
  std::string choices;
  for (const auto& c : kControllers) {
    if (name == c.name) return c.kind;
    choices += choices.empty() ? c.name : std::string(", ") + c.name;
  }
  throw std::invalid_argument("--controller: expected one of " + choices + "; got '" + name + "'");
}

const char* controller_name(ControllerKind kind) noexcept {
  for (const auto& c : kControllers) {
    if (c.kind == kind) return c.name;
  }
  return "unknown";
}

NetInput parse_nn_input(const std::string& name) {
  if (name == "measured") return NetInput::kMeasuredReference;
  if (name == "desired") return NetInput::kDesired;
  throw std::invalid_argument("--nn-input: expected measured or desired, got '" + name + "'");
}

const char* nn_input_name(NetInput input) noexcept {
  return input == NetInput::kDesired ? "desired" : "measured";
}

const char* FirmwareOptions::usage() {
  return R"(armloop_firmware: fixed-rate control of the two-link arm over CAN (ASMC, learned nets).

  --bus SPEC              udp | udp://GROUP:PORT | socketcan://IFACE   (udp)
  --clock MODE            lockstep (ticks on the simulator's Sim_Sync) | realtime   (lockstep)
  --rate HZ               loop rate   (1000)
  --duration S            run length; the drives are set IDLE at the end   (10)
  --nodes A,B             CAN node ids of the joint drives   (0,1)
  --gear A,B              motor turns per joint turn   (1,1)
  --direction A,B         +1/-1 per joint   (1,1)
  --zero-offset A,B       motor turns at joint angle 0   (0,0)
  --controller NAME       asmc | none | lstm | gru | lstm+asmc | gru+asmc   (asmc)
                          lstm, gru: tau = tau_NN (eq. 32); +asmc: tau_NN - K S - Gamma int(S)
                          (eq. 15); a non-finite or absurd net output runs the ASMC that tick
  --precision P           f32 | s8: which committed models the learned controllers run   (f32)
  --nn-input WHAT         measured: (q, dq) measured and the sliding qdd_r | desired:
                          the trajectory's (q_d, dq_d, qdd_d)   (measured)
  --trajectory SPEC       sines:SEED or FILE.csv; repeatable, first is selected   (sines:1)
                          or cartesian:circle[:RADIUS_M[:PERIOD_S]]: the tool point on a circle
                          through its start point (elbow bent), q_r solved by the IK every tick
  --tau-max A,B           joint torque saturation, N m   (350,150)
  --encoder-stale-ticks N latch ENCODER_STALE beyond N ticks without a valid estimate   (3)
  --heartbeat-timeout S   latch HEARTBEAT_LOST after S without a heartbeat   (0.25)
  --tracking-limit RAD    latch TRACKING_LIMIT beyond this |q - q_desired|   (0.35)
  --no-autostart          hold the start pose until an operator sends CMD_START
  --arm-timeout S         time allowed for the drives to arm   (5)
  --lcm-url URL           (udpm://239.255.76.67:7667?ttl=0)
  --status-decimation N   publish ARMLOOP_STATUS every N ticks, 0 = never   (10)
  --trace-csv PATH        every tick to a CSV file
  --stats-json PATH       counters and timing at exit
  --telemetry-capacity N  telemetry queue length (default: the whole run, capped at 2^20)
  --sched-fifo PRIO       run the loop SCHED_FIFO at PRIO (needs CAP_SYS_NICE)
  --mlockall              lock all memory (needs CAP_IPC_LOCK)
  --cpu N                 pin the loop thread to CPU N
  --lockstep-timeout S    give up when no Sim_Sync arrives for S   (2)
  --self-test             check the NN kernels and the ASMC on this machine, then exit
                          (0: all passed; docs/deploy.md)
)";
}

FirmwareOptions FirmwareOptions::parse(int argc, char** argv) {
  util::Flags flags(argc, argv);
  FirmwareOptions o;
  o.bus = io::parse_bus_spec(flags.text("bus", "udp"));

  o.loop.clock = util::parse_clock_mode(flags.text("clock", "lockstep"));
  if (o.loop.clock == ClockMode::kLockstep) o.bus.busy_poll_ns = io::kLockstepBusyPollNs;
  o.loop.rate_hz = flags.number("rate", 1000.0);
  if (!(o.loop.rate_hz >= 10.0 && o.loop.rate_hz <= 20000.0)) {
    throw std::invalid_argument("--rate: expected 10..20000 Hz");
  }
  // Durations, timeouts and limits: finite and > 0, or the flag is named.
  auto positive = [&flags](const char* name, double fallback) {
    const double v = flags.number(name, fallback);
    if (!(std::isfinite(v) && v > 0.0)) {
      throw std::invalid_argument(std::string("--") + name + ": must be finite and > 0");
    }
    return v;
  };
  o.duration_s = positive("duration", 10.0);
  o.loop.ticks = static_cast<int64_t>(std::llround(o.duration_s * o.loop.rate_hz));
  o.loop.lockstep_timeout_s = positive("lockstep-timeout", 2.0);

  const auto nodes = flags.numbers<kJoints>("nodes", {0, 1});
  const auto gear = flags.numbers<kJoints>("gear", {1, 1});
  const auto direction = flags.numbers<kJoints>("direction", {1, 1});
  const auto zero = flags.numbers<kJoints>("zero-offset", {0, 0});
  for (int j = 0; j < kJoints; ++j) {
    if (nodes[j] < 0 || nodes[j] > 63 || nodes[j] != std::floor(nodes[j])) {
      throw std::invalid_argument("--nodes: node ids are integers 0..63");
    }
    // Checked before the int conversion, which would turn 1.5 into 1.
    if (direction[j] != 1.0 && direction[j] != -1.0) {
      throw std::invalid_argument("--direction: expected +1 or -1 per joint");
    }
    o.drives[j].node_id = static_cast<uint8_t>(nodes[j]);
    o.drives[j].mapping = can::DriveMapping{gear[j], static_cast<int>(direction[j]), zero[j]};
    try {
      o.drives[j].mapping.validate();
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("--gear/--zero-offset, joint " + std::to_string(j) + ": " + e.what());
    }
  }
  for (int a = 0; a < kJoints; ++a) {
    for (int b = a + 1; b < kJoints; ++b) {
      if (o.drives[a].node_id == o.drives[b].node_id) {
        throw std::invalid_argument("--nodes: the drives need different node ids");
      }
    }
    if (o.loop.clock == ClockMode::kLockstep && o.drives[a].node_id == can::node_of(can::kSimSyncId)) {
      throw std::invalid_argument("--nodes: node " + std::to_string(can::node_of(can::kSimSyncId)) +
                                  " is taken by Sim_Sync (id 0x080) in lockstep");
    }
  }

  o.controller_kind = parse_controller(flags.text("controller", "asmc"));
  o.precision = learned::parse_precision(flags.text("precision", "f32"));
  o.nn_input = parse_nn_input(flags.text("nn-input", "measured"));
  const auto trajectories = flags.all("trajectory");
  if (!trajectories.empty()) o.trajectories = trajectories;
  const Vec2 default_tau_max = twolink_default_tau_max();
  o.tau_max = flags.numbers<kJoints>("tau-max", {default_tau_max(0), default_tau_max(1)});
  for (double t : o.tau_max) {
    if (!(std::isfinite(t) && t > 0.0)) throw std::invalid_argument("--tau-max: limits must be finite and > 0");
  }
  o.encoder_stale_ticks = static_cast<int>(flags.integer("encoder-stale-ticks", 3));
  if (o.encoder_stale_ticks < 1) throw std::invalid_argument("--encoder-stale-ticks: must be >= 1");
  o.heartbeat_timeout_s = positive("heartbeat-timeout", 0.25);
  o.tracking_limit_rad = positive("tracking-limit", 0.35);
  o.autostart = !flags.flag("no-autostart");
  o.arm_timeout_s = positive("arm-timeout", 5.0);

  o.publisher.lcm_url = flags.text("lcm-url", o.publisher.lcm_url);
  o.publisher.status_decimation = static_cast<int>(flags.integer("status-decimation", 10));
  if (o.publisher.status_decimation < 0) throw std::invalid_argument("--status-decimation: must be >= 0");
  o.publisher.trace_csv = flags.text("trace-csv", "");
  o.publisher.rate_hz = o.loop.rate_hz;
  o.stats_json = flags.text("stats-json", "");
  const long telemetry_capacity = flags.integer("telemetry-capacity", 0);
  if (telemetry_capacity < 0 || telemetry_capacity > (1L << 30)) {
    throw std::invalid_argument("--telemetry-capacity: expected 0..2^30 records");
  }
  o.telemetry_capacity = static_cast<size_t>(telemetry_capacity);

  o.sched_fifo_priority = static_cast<int>(flags.integer("sched-fifo", 0));
  o.mlockall = flags.flag("mlockall");
  o.cpu = static_cast<int>(flags.integer("cpu", -1));
  flags.reject_unknown();
  return o;
}

}  // namespace armloop::app
