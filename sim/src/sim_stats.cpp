#include "armloop/sim/sim_stats.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace armloop::sim {
namespace {

const char* clock_name(ClockMode c) { return c == ClockMode::kLockstep ? "lockstep" : "realtime"; }

// Counters keyed by their codec names; zero entries are left out.
template <typename Enum, size_t N>
std::string counter_map(const std::array<uint64_t, N>& counts) {
  std::string s = "{";
  bool first = true;
  for (size_t i = 0; i < N; ++i) {
    if (counts[i] == 0) continue;
    s += first ? "" : ", ";
    s += "\"" + std::string(can::to_string(static_cast<Enum>(i))) + "\": " + std::to_string(counts[i]);
    first = false;
  }
  return s + "}";
}

uint64_t sum(const std::array<uint64_t, FrameCounters::kKinds>& a) {
  uint64_t s = 0;
  for (uint64_t v : a) s += v;
  return s;
}

uint64_t rejected(const FrameCounters& f) {
  uint64_t s = 0;
  for (uint64_t v : f.rx_rejected) s += v;
  return s;
}

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

}  // namespace

const char* to_string(EndReason reason) noexcept {
  switch (reason) {
    case EndReason::kDuration: return "duration";
    case EndReason::kHostIdle: return "host_idle";
    case EndReason::kIdleExit: return "idle_exit";
    case EndReason::kStopRequested: return "stop_requested";
  }
  return "unknown";
}

void write_stats_json(const std::string& path, const SimStats& s) {
  std::string j = "{\n";
  j += "  \"clock\": \"" + std::string(clock_name(s.clock)) + "\",\n";
  j += "  \"end_reason\": \"" + std::string(to_string(s.end_reason)) + "\",\n";
  j += "  \"steps\": " + std::to_string(s.steps) + ",\n";
  j += "  \"sim_time_s\": " + number(s.sim_time_s) + ",\n";
  j += "  \"wall_time_s\": " + number(s.wall_time_s) + ",\n";
  j += "  \"run_wall_time_s\": " + number(s.run_wall_time_s) + ",\n";
  j += "  \"realtime_factor\": " + number(s.realtime_factor) + ",\n";
  j += "  \"deadline_misses\": " + std::to_string(s.deadline_misses) + ",\n";
  j += "  \"truth_published\": " + std::to_string(s.truth_published) + ",\n";
  const FrameCounters& f = s.frames;
  j += "  \"frames\": {\n";
  j += "    \"tx\": " + counter_map<can::MessageKind>(f.tx) + ",\n";
  j += "    \"rx\": " + counter_map<can::MessageKind>(f.rx) + ",\n";
  j += "    \"rx_malformed\": " + counter_map<can::DecodeStatus>(f.rx_rejected) + ",\n";
  j += "    \"tx_malformed_injected\": " + std::to_string(f.tx_malformed) + ",\n";
  j += "    \"tx_failed\": " + std::to_string(f.tx_failed) + ",\n";
  j += "    \"rx_io_errors\": " + std::to_string(f.rx_io_errors) + ",\n";
  j += "    \"outbox_overflow\": " + std::to_string(f.outbox_overflow) + "\n";
  j += "  },\n";
  j += "  \"bus\": " + io::to_json(s.bus) + ",\n";
  j += "  \"axes\": [\n";
  for (size_t i = 0; i < s.axes.size(); ++i) {
    const AxisReport& a = s.axes[i];
    const AxisCounters& c = a.counters;
    j += "    {\"node_id\": " + std::to_string(a.node_id) +
         ", \"state\": " + std::to_string(static_cast<int>(a.state)) +
         ", \"active_errors\": " + std::to_string(a.active_errors) +
         ", \"disarm_reason\": " + std::to_string(a.disarm_reason) +
         ", \"commands\": " + std::to_string(c.commands) +
         ", \"torque_commands\": " + std::to_string(c.torque_commands) +
         ", \"rejected_nonfinite_torque\": " + std::to_string(c.rejected_nonfinite_torque) +
         ", \"arm_refusals\": " + std::to_string(c.arm_refusals) +
         ", \"watchdog_trips\": " + std::to_string(c.watchdog_trips) +
         ", \"suppressed_frames\": " + std::to_string(c.suppressed_frames) + "}";
    j += i + 1 < s.axes.size() ? ",\n" : "\n";
  }
  j += "  ]\n}\n";

  std::FILE* file = std::fopen(path.c_str(), "w");
  if (file == nullptr) {
    throw std::runtime_error("--stats-json " + path + ": cannot open (" + std::strerror(errno) + ")");
  }
  const bool written = std::fputs(j.c_str(), file) >= 0;
  if (std::fclose(file) != 0 || !written) {
    throw std::runtime_error("--stats-json " + path + ": write failed (" + std::strerror(errno) + ")");
  }
}

std::string summary_line(const SimStats& s) {
  return std::string("armloop_sim: ") + clock_name(s.clock) + " run ended (" + to_string(s.end_reason) +
         "): " + std::to_string(s.steps) + " steps, sim " + number(s.sim_time_s) + " s in " +
         number(s.run_wall_time_s) + " s wall (x" + number(s.realtime_factor) + "), frames tx " +
         std::to_string(sum(s.frames.tx) + s.frames.tx_malformed) + " rx " + std::to_string(sum(s.frames.rx)) +
         " rejected " + std::to_string(rejected(s.frames)) + ", deadline misses " +
         std::to_string(s.deadline_misses);
}

}  // namespace armloop::sim
