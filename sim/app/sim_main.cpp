// armloop_sim: parses the flags, opens the bus, runs the SimEngine, writes
// the stats. Everything else lives in the sim libraries (tests embed them).
#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <exception>
#include <memory>
#include <stdexcept>
#include <string>

#include "armloop/io/can_bus.hpp"
#include "armloop/sim/sim_engine.hpp"
#include "armloop/sim/sim_options.hpp"
#include "armloop/sim/sim_stats.hpp"

namespace {

constexpr int kExitOk = 0;
constexpr int kExitSetupError = 1;
constexpr int kExitBadFlags = 2;
constexpr int kExitHostSilent = 3;

std::atomic<bool> g_stop{false};
static_assert(std::atomic<bool>::is_always_lock_free, "the signal handler needs a lock-free flag");

extern "C" void on_signal(int) { g_stop.store(true, std::memory_order_relaxed); }

void install_signal_handlers() {
  struct sigaction sa;
  std::memset(&sa, 0, sizeof sa);
  sa.sa_handler = on_signal;  // no SA_RESTART: let sleeps and polls end early
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

bool wants_help(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--help") == 0 || std::strcmp(argv[i], "-h") == 0) return true;
  }
  return false;
}

}  // namespace

int main(int argc, char** argv) {
  using armloop::sim::SimOptions;
  if (wants_help(argc, argv)) {
    std::fputs(SimOptions::usage(), stdout);
    return kExitOk;
  }
  SimOptions options;
  try {
    options = SimOptions::parse(argc, argv);
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "armloop_sim: %s\n(see armloop_sim --help)\n", e.what());
    return kExitBadFlags;
  }

  try {
    const std::unique_ptr<armloop::io::CanBus> bus = armloop::io::open_can_bus(options.bus);
    armloop::sim::SimEngine engine(options, *bus);
    install_signal_handlers();
    const armloop::sim::SimStats stats = engine.run(g_stop);
    if (!options.stats_json_path.empty()) armloop::sim::write_stats_json(options.stats_json_path, stats);
    const bool host_silent = stats.end_reason == armloop::sim::EndReason::kIdleExit;
    std::fprintf(stderr, "%s on %s%s\n", armloop::sim::summary_line(stats).c_str(), bus->describe().c_str(),
                 host_silent ? " (no host frame within --idle-exit)" : "");
    return host_silent ? kExitHostSilent : kExitOk;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "armloop_sim: %s\n", e.what());
    return kExitSetupError;
  }
}
