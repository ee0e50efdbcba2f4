// armloop_firmware: the control binary. Set-up (may throw, may allocate),
// then the fixed-rate loop (neither), then an orderly shutdown that leaves
// every drive IDLE.
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <exception>
#include <memory>
#include <string>
#include <vector>

#include "armloop/app/control_loop.hpp"
#include "armloop/app/drive_bank.hpp"
#include "armloop/app/firmware_nets.hpp"
#include "armloop/app/firmware_options.hpp"
#include "armloop/app/ik_server.hpp"
#include "armloop/app/publisher.hpp"
#include "armloop/app/rt_setup.hpp"
#include "armloop/app/self_test.hpp"
#include "armloop/app/stats_report.hpp"
#include "armloop/cartesian/circle_trajectory.hpp"
#include "armloop/core/controller.hpp"
#include "armloop/core/trajectory.hpp"
#include "armloop/core/twolink_defaults.hpp"
#include "armloop/core/twolink_model.hpp"
#include "armloop/io/can_bus.hpp"

namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

using namespace armloop;
using namespace armloop::app;

std::vector<io::CanFilter> drive_filters(const FirmwareOptions& o) {
  std::vector<io::CanFilter> filters;
  for (const auto& d : o.drives) filters.push_back({static_cast<uint32_t>(d.node_id) << 5, 0x7E0});
  filters.push_back({can::kSimSyncId, 0x7FF});
  return filters;
}

// The paper's controller (twolink_default_params) with the safety limits
// the command line asked for.
ControllerParams<kJoints, TwoLinkModel> make_params(const FirmwareOptions& o) {
  auto p = twolink_default_params(o.loop.rate_hz);
  p.limits.tau_max = Vec2(o.tau_max[0], o.tau_max[1]);
  p.gains.integral_torque_limit = p.limits.tau_max;
  p.limits.encoder_stale_ticks = static_cast<uint32_t>(o.encoder_stale_ticks);
  p.limits.heartbeat_timeout_ticks =
      static_cast<uint32_t>(std::ceil(o.heartbeat_timeout_s * o.loop.rate_hz));
  p.limits.tracking_error_limit_rad = o.tracking_limit_rad;
  p.nn_torque_bound = 2.0 * p.limits.tau_max;  // why 2x: ControllerParams
  p.nn_input = o.nn_input;
  return p;
}

// Builds every trajectory of the options. Built-in ones start where the arm
// is (`anchor`); files are absolute.
std::vector<std::unique_ptr<Trajectory<kJoints>>> make_trajectories(const FirmwareOptions& o,
                                                                    const Vec2& anchor) {
  std::vector<std::unique_ptr<Trajectory<kJoints>>> out;
  for (const auto& spec : o.trajectories) out.push_back(cartesian::make_reference_trajectory(spec, anchor));
  return out;
}

int run(const FirmwareOptions& o) {
  // Bad trajectory specs or files and bad models fail here, before any
  // drive is armed.
  // The check's anchor has the elbow bent: a Cartesian reference refuses a
  // straight elbow (singular), and the real start pose is only known later.
  make_trajectories(o, Vec2(-kPi / 2, kPi / 2));
  FirmwareNets nets(o.precision);
  std::fprintf(stderr, "[firmware] controller %s; learned nets %s (%s, kernels: %s), input %s\n",
               controller_name(o.controller_kind), nets.describe().c_str(),
               nets.trained() ? "trained" : "UNTRAINED", armloop_nn_kernel_path(),
               nn_input_name(o.nn_input));

  auto bus = io::open_can_bus(o.bus);
  bus->set_filters(drive_filters(o));
  DriveBank<kJoints> drives(*bus, o.drives);
  std::fprintf(stderr, "[firmware] arming %d drives on %s\n", kJoints, bus->describe().c_str());
  drives.arm(o.arm_timeout_s);
  const Vec2 q_start = drives.feedback().q;

  const auto trajectories = make_trajectories(o, q_start);
  std::vector<const Trajectory<kJoints>*> trajectory_ptrs;
  for (const auto& t : trajectories) trajectory_ptrs.push_back(t.get());
  const auto params = make_params(o);
  auto workspace = std::make_unique<ControllerWorkspace<kJoints>>();
  init_workspace(*workspace, trajectory_ptrs.data(), static_cast<int>(trajectory_ptrs.size()),
                 q_start, nets.nets(), o.controller_kind);

  OperatorMailbox mailbox;
  if (o.autostart) mailbox.post_start();
  const size_t capacity = o.telemetry_capacity != 0
                              ? o.telemetry_capacity
                              : static_cast<size_t>(std::min<int64_t>(o.loop.ticks + 1024, 1 << 20));
  SpscQueue<TelemetryRecord<kJoints>> telemetry(capacity);
  Publisher<kJoints> publisher(o.publisher, telemetry, mailbox);
  publisher.start();  // before the real-time settings, so it doesn't inherit them
  // IK requests over LCM, solved on the server's own thread, never in the tick.
  IkServer ik_server(o.publisher.lcm_url);
  ik_server.start();
  std::fprintf(stderr, "[firmware] IK server on %s -> %s (tsai7 seed: %s)\n", kIkRequestChannel,
               kIkResultChannel, ik_server.tsai7_seed_name());

  if (o.mlockall) lock_memory();
  if (o.sched_fifo_priority > 0) use_fifo_scheduling(o.sched_fifo_priority);
  if (o.cpu >= 0) pin_to_cpu(o.cpu);

  LoopConfig loop_config = o.loop;
  loop_config.stop_requested = &g_stop;
  loop_config.nn_timer = nets.timer();
  ControlLoop<kJoints, TwoLinkModel> loop(loop_config, params, *workspace, drives, *bus, mailbox,
                                          telemetry);
  const LoopStats stats = loop.run(drives.take_sync_seen_during_setup());

  drives.send_axis_state(can::AxisState::kIdle);
  ik_server.stop();
  publisher.stop();

  StatsReport report{o, stats, *workspace, drives, bus->counters(), publisher.counters(),
                     telemetry.dropped(), nets.describe(), nets.trained(), &ik_server, {}};
  for (const auto& t : trajectories) {
    if (const auto* c = dynamic_cast<const cartesian::CircleTrajectory*>(t.get())) report.cartesian.push_back(c);
  }
  if (!o.stats_json.empty()) write_stats_json(o.stats_json, report);
  print_summary(stderr, report);
  if (stats.ended_by_timeout) {
    std::fprintf(stderr, "[firmware] error: no Sim_Sync for %.1f s; is armloop_sim running in lockstep?\n",
                 o.loop.lockstep_timeout_s);
    return 3;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--help") == 0 || std::strcmp(argv[i], "-h") == 0) {
      std::fputs(FirmwareOptions::usage(), stdout);
      return 0;
    }
    if (std::strcmp(argv[i], "--self-test") == 0) return run_self_test(stdout) == 0 ? 0 : 1;
  }
  FirmwareOptions options;
  try {
    options = FirmwareOptions::parse(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "armloop_firmware: %s\n(see --help)\n", e.what());
    return 2;
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  try {
    return run(options);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "armloop_firmware: %s\n", e.what());
    return 1;
  }
}
