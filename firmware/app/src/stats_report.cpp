#include "armloop/app/stats_report.hpp"

#include <cerrno>
#include <cstring>
#include <stdexcept>

#include "armloop_nn/armloop_nn.h"

namespace armloop::app {

namespace {

unsigned long long u(uint64_t v) { return static_cast<unsigned long long>(v); }
long long i(int64_t v) { return static_cast<long long>(v); }

}  // namespace

void write_stats_json(const std::string& path, const StatsReport& r) {
  const DriveCounters& d = r.drive_bank.counters();
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) {
    throw std::runtime_error("stats: cannot write '" + path + "': " + std::strerror(errno));
  }
  const bool lockstep = r.options.loop.clock == ClockMode::kLockstep;
  const double sim_s = static_cast<double>(r.loop.ticks) / r.options.loop.rate_hz;
  std::fprintf(f, "{\n");
  std::fprintf(f, "  \"clock\": \"%s\",\n", lockstep ? "lockstep" : "realtime");
  std::fprintf(f, "  \"rate_hz\": %.6g,\n", r.options.loop.rate_hz);
  std::fprintf(f, "  \"bus_kind\": \"%s\",\n", r.options.bus.kind == io::BusKind::kUdp ? "udp" : "socketcan");
  std::fprintf(f, "  \"ticks\": %lld,\n", i(r.loop.ticks));
  std::fprintf(f, "  \"wall_s\": %.6f,\n", r.loop.wall_s);
  std::fprintf(f, "  \"realtime_factor\": %.6g,\n", r.loop.wall_s > 0 ? sim_s / r.loop.wall_s : 0.0);
  std::fprintf(f, "  \"deadline_misses\": %lld,\n", i(r.loop.deadline_misses));
  std::fprintf(f, "  \"lockstep_timeouts\": %lld,\n", i(r.loop.lockstep_timeouts));
  std::fprintf(f, "  \"ended_by_signal\": %s,\n", r.loop.ended_by_signal ? "true" : "false");
  std::fprintf(f, "  \"max_compute_ns\": %lld,\n", i(r.loop.max_compute_ns));
  std::fprintf(f, "  \"output_guard_trips\": %llu,\n", u(r.loop.output_guard_trips));
  std::fprintf(f, "  \"faults\": %u,\n", r.workspace.faults);
  std::fprintf(f, "  \"warnings\": %u,\n", r.workspace.warnings);
  std::fprintf(f, "  \"controller\": \"%s\",\n", controller_name(r.workspace.controller));
  // The learned nets: what was offered and how long their steps took
  // (ticks on which a net stepped; per-tick values are the trace's nn_us).
  const DurationHistogram& nn = r.loop.nn_step;
  const double mean_nn_ns =
      nn.count() > 0 ? static_cast<double>(r.loop.nn_total_ns) / static_cast<double>(nn.count()) : 0.0;
  std::fprintf(f, "  \"nn\": {\"models\": \"%s\", \"models_trained\": %s, \"precision\": \"%s\", "
                  "\"input\": \"%s\", \"kernel_path\": \"%s\", \"steps\": %lld, \"mean_step_ns\": %.1f, "
                  "\"p50_step_ns\": %.0f, \"p99_step_ns\": %.0f, \"max_step_ns\": %u, "
                  "\"fallback_ticks\": %lld},\n",
               r.nn_models.c_str(), r.nn_models_trained ? "true" : "false",
               learned::to_string(r.options.precision), nn_input_name(r.options.nn_input),
               armloop_nn_kernel_path(), i(nn.count()), mean_nn_ns, nn.quantile_ns(0.5),
               nn.quantile_ns(0.99), nn.max_ns(), i(r.workspace.nn_fallback_ticks));
  if (r.ik_server != nullptr) {
    // ARMLOOP_IK_REQUEST answers by status; invalid includes undecodable.
    const IkServerCounters& k = r.ik_server->counters();
    std::fprintf(f, "  \"ik_server\": {\"requests\": %llu, \"converged\": %llu, \"not_converged\": %llu, "
                    "\"unreachable\": %llu, \"invalid\": %llu, \"undecodable\": %llu, \"max_solve_ns\": %llu, "
                    "\"tsai7_seed\": \"%s\"},\n",
                 u(k.requests.load()), u(k.converged.load()), u(k.not_converged.load()), u(k.unreachable.load()),
                 u(k.invalid.load()), u(k.undecodable.load()), u(k.max_solve_ns.load()), r.ik_server->tsai7_seed_name());
  }
  // The Cartesian references: the tick's IK per sample (iterations are FK +
  // Jacobian evaluations; time is part of the trace's control_us).
  std::fprintf(f, "  \"reference_held_ticks\": %lld,\n", i(r.workspace.reference_held_ticks));
  std::fprintf(f, "  \"cartesian\": [");
  for (size_t k = 0; k < r.cartesian.size(); ++k) {
    const cartesian::CartesianStats& c = r.cartesian[k]->stats();
    const double mean_it = c.samples > 0 ? static_cast<double>(c.iterations_total) / static_cast<double>(c.samples) : 0.0;
    std::fprintf(f, "%s{\"name\": \"%s\", \"samples\": %lld, \"held\": %lld, \"singular_guard\": %lld, "
                    "\"mean_iterations\": %.3f, \"max_iterations\": %d, \"max_err_m\": %.3e}",
                 k == 0 ? "" : ", ", r.cartesian[k]->name().c_str(), i(c.samples), i(c.held), i(c.singular_guard),
                 mean_it, c.max_iterations, c.max_err_m);
  }
  std::fprintf(f, "],\n");
  std::fprintf(f, "  \"final_mode\": %d,\n", static_cast<int>(r.workspace.mode));
  std::fprintf(f, "  \"rejected_starts\": %lld,\n", i(r.workspace.rejected_starts));
  std::fprintf(f, "  \"telemetry_dropped\": %llu,\n", u(r.telemetry_dropped));
  std::fprintf(f, "  \"drive_errors\": [");
  for (int j = 0; j < kJoints; ++j) {
    // What each drive last answered to Get_Error (asked when its heartbeat
    // reported an error), and what its last heartbeat said.
    const can::ErrorStatus& e = r.drive_bank.error_status(j);
    std::fprintf(f, "%s{\"node_id\": %d, \"heartbeat_axis_error\": %u, \"active_errors\": %u, "
                    "\"disarm_reason\": %u}",
                 j == 0 ? "" : ", ", r.drive_bank.drives()[j].node_id,
                 r.drive_bank.feedback().axis_error[j], e.active_errors, e.disarm_reason);
  }
  std::fprintf(f, "],\n");
  std::fprintf(f, "  \"drives\": {\"encoder_frames\": %llu, \"heartbeats\": %llu, "
                  "\"rejected_nonfinite\": %llu, \"bad_frames\": %llu, \"ignored_frames\": %llu, "
                  "\"error_frames\": %llu, \"sync_frames\": %llu, \"tx_failed\": %llu},\n",
               u(d.encoder_frames), u(d.heartbeats), u(d.rejected_nonfinite),
               u(d.bad_frames), u(d.ignored_frames), u(d.error_frames),
               u(d.sync_frames), u(d.tx_failed));
  std::fprintf(f, "  \"bus\": %s,\n", io::to_json(r.bus).c_str());
  std::fprintf(f, "  \"lcm\": {\"status_published\": %llu, \"commands\": %llu, \"estops\": %llu, "
                  "\"bad_messages\": %llu, \"trace_records\": %llu}\n",
               u(r.publisher.status_published.load()), u(r.publisher.commands.load()),
               u(r.publisher.estops.load()), u(r.publisher.bad_messages.load()),
               u(r.publisher.records_written.load()));
  std::fprintf(f, "}\n");
  std::fclose(f);
}

void print_summary(std::FILE* out, const StatsReport& r) {
  const DriveCounters& d = r.drive_bank.counters();
  const double sim_s = static_cast<double>(r.loop.ticks) / r.options.loop.rate_hz;
  std::fprintf(out,
               "[firmware] %lld ticks (%.2f s) in %.2f s wall (x%.1f), %lld deadline misses, "
               "max tick %.1f us, faults 0x%X, bad frames %llu, telemetry dropped %llu\n",
               i(r.loop.ticks), sim_s, r.loop.wall_s, r.loop.wall_s > 0 ? sim_s / r.loop.wall_s : 0.0,
               i(r.loop.deadline_misses), static_cast<double>(r.loop.max_compute_ns) * 1e-3,
               r.workspace.faults, u(r.bus.rx_malformed + d.bad_frames),
               u(r.telemetry_dropped));
  const DurationHistogram& nn = r.loop.nn_step;
  if (nn.count() > 0 || r.workspace.warnings != 0) {
    std::fprintf(out, "[firmware] %lld net steps, p50 %.2f us, p99 %.2f us, max %.1f us; %lld fallback ticks, "
                      "warnings 0x%X\n",
                 i(nn.count()), 1e-3 * nn.quantile_ns(0.5), 1e-3 * nn.quantile_ns(0.99), 1e-3 * nn.max_ns(),
                 i(r.workspace.nn_fallback_ticks), r.workspace.warnings);
  }
}

}  // namespace armloop::app
