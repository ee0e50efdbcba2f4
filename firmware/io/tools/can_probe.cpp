// armloop_can_probe: candump/cansend for armloop's CAN backends, with the
// frames decoded by the C++ ODrive codec on request. A real C++ peer for the
// interop tests and a field tool for either bus.
//
//   armloop_can_probe [--bus SPEC] send FRAME... [--decode]
//   armloop_can_probe [--bus SPEC] dump [--count N] [--timeout S] [--decode] [--filter ID:MASK]...
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <chrono>
#include <exception>
#include <stdexcept>
#include <string>
#include <vector>

#include "armloop/io/can_bus.hpp"
#include "decoded_text.hpp"
#include "frame_text.hpp"

namespace {

using armloop::io::CanBus;
using armloop::io::CanFilter;
using armloop::io::CanFrame;
using Clock = std::chrono::steady_clock;

constexpr int kExitFailure = 1;
constexpr int kExitUsage = 2;

constexpr const char* kUsage =
    "usage: armloop_can_probe [--bus SPEC] send FRAME... [--decode]\n"
    "       armloop_can_probe [--bus SPEC] dump [--count N] [--timeout S] [--decode] [--filter ID:MASK]...\n"
    "\n"
    "  --bus SPEC        udp (default), udp://GROUP:PORT, socketcan, socketcan://IFACE\n"
    "  FRAME             cansend syntax: 009#0011223344556677, 18DAF110#01, 001#R, 001#R8\n"
    "  --count N         dump: stop after N frames (exit 1 if the timeout comes first)\n"
    "  --timeout S       dump: stop after S seconds in all\n"
    "  --decode          append the ODrive CAN Simple decoding of each frame\n"
    "  --filter ID:MASK  dump: hex acceptance filter, as candump (repeatable)\n"
    "\n"
    "Lines read like candump -ta: (<unix time>) <bus> <frame>. The last line\n"
    "holds the bus counters.\n";

volatile std::sig_atomic_t g_stop = 0;
void request_stop(int) { g_stop = 1; }

struct Options {
  std::string bus_spec = "udp";
  std::string command;
  std::vector<CanFrame> frames;  // parsed up front: a typo sends nothing
  std::vector<CanFilter> filters;
  unsigned long long count = 0;  // 0: unlimited
  double timeout_s = -1.0;       // < 0: none
  bool decode = false;
};

struct UsageError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

CanFilter parse_filter(const std::string& text) {
  const size_t colon = text.find(':');
  try {
    if (colon == std::string::npos) throw std::invalid_argument("no ':'");
    return CanFilter{static_cast<uint32_t>(std::stoul(text.substr(0, colon), nullptr, 16)),
                     static_cast<uint32_t>(std::stoul(text.substr(colon + 1), nullptr, 16))};
  } catch (const std::logic_error&) {
    throw UsageError("--filter '" + text + "': expected hex ID:MASK, e.g. 009:7FF");
  }
}

CanFrame parse_frame_argument(const std::string& text) {
  try {
    return armloop::probe::parse_frame(text);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
}

Options parse_options(int argc, char** argv) {
  Options options;
  auto value_of = [&](int& i) -> std::string {
    if (i + 1 >= argc) throw UsageError(std::string(argv[i]) + " needs a value");
    return argv[++i];
  };
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    try {
      if (arg == "--bus") {
        options.bus_spec = value_of(i);
      } else if (arg == "--count") {
        options.count = std::stoull(value_of(i));
      } else if (arg == "--timeout") {
        options.timeout_s = std::stod(value_of(i));
      } else if (arg == "--decode") {
        options.decode = true;
      } else if (arg == "--filter") {
        options.filters.push_back(parse_filter(value_of(i)));
      } else if (arg == "-h" || arg == "--help") {
        std::fputs(kUsage, stdout);
        std::exit(0);
      } else if (!arg.empty() && arg[0] == '-') {
        throw UsageError("unknown option " + arg);
      } else if (options.command.empty()) {
        options.command = arg;
      } else {
        options.frames.push_back(parse_frame_argument(arg));
      }
    } catch (const UsageError&) {
      throw;
    } catch (const std::logic_error&) {  // std::stoull / std::stod
      throw UsageError(arg + ": '" + argv[i] + "' is not a number");
    }
  }
  if (options.command == "send") {
    if (options.frames.empty()) throw UsageError("send needs at least one FRAME");
    if (options.count != 0 || options.timeout_s >= 0 || !options.filters.empty()) {
      throw UsageError("--count, --timeout and --filter belong to dump");
    }
  } else if (options.command == "dump") {
    if (!options.frames.empty()) throw UsageError("dump takes no FRAME arguments");
  } else {
    throw UsageError(options.command.empty() ? "missing command (send or dump)"
                                             : "unknown command '" + options.command + "'");
  }
  return options;
}

double unix_time_s() {
  using namespace std::chrono;
  return duration<double>(system_clock::now().time_since_epoch()).count();
}

void print_frame(const CanBus& bus, const CanFrame& frame, bool decode) {
  std::string line = armloop::probe::format_frame(frame);
  if (decode) line += "  " + armloop::probe::describe_decoded(frame);
  std::printf("(%.6f) %s %s\n", unix_time_s(), bus.describe().c_str(), line.c_str());
  std::fflush(stdout);  // a reader on a pipe sees each frame as it comes
}

void print_counters(const CanBus& bus) {
  const armloop::io::BusCounters& c = bus.counters();
  std::printf(
      "counters tx_frames=%llu tx_data_bytes=%llu tx_failed=%llu rx_frames=%llu rx_filtered=%llu "
      "rx_malformed=%llu rx_error_frames=%llu\n",
      static_cast<unsigned long long>(c.tx_frames), static_cast<unsigned long long>(c.tx_data_bytes),
      static_cast<unsigned long long>(c.tx_failed), static_cast<unsigned long long>(c.rx_frames),
      static_cast<unsigned long long>(c.rx_filtered), static_cast<unsigned long long>(c.rx_malformed),
      static_cast<unsigned long long>(c.rx_error_frames));
  std::fflush(stdout);
}

const char* to_string(armloop::io::SendStatus status) {
  using armloop::io::SendStatus;
  switch (status) {
    case SendStatus::kOk: return "ok";
    case SendStatus::kWouldBlock: return "would block (send buffer full)";
    case SendStatus::kInvalid: return "invalid frame";
    case SendStatus::kIoError: return "I/O error";
  }
  return "unknown";
}

int run_send(CanBus& bus, const Options& options) {
  int rc = 0;
  for (const CanFrame& frame : options.frames) {
    const armloop::io::SendStatus status = bus.send(frame);
    if (status != armloop::io::SendStatus::kOk) {
      std::fprintf(stderr, "armloop_can_probe: send %s: %s\n", armloop::probe::format_frame(frame).c_str(),
                   to_string(status));
      rc = kExitFailure;
      continue;
    }
    print_frame(bus, frame, options.decode);
  }
  print_counters(bus);
  return rc;
}

int run_dump(CanBus& bus, const Options& options) {
  bus.set_filters(options.filters);
  std::fprintf(stderr, "armloop_can_probe: listening on %s\n", bus.describe().c_str());
  std::fflush(stderr);

  constexpr auto kSlice = std::chrono::milliseconds(100);  // how often a signal is noticed
  const bool has_deadline = options.timeout_s >= 0;
  const auto deadline =
      Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(
                         has_deadline ? options.timeout_s : 0.0));
  unsigned long long received = 0;
  auto want_more = [&] { return options.count == 0 || received < options.count; };

  while (g_stop == 0 && want_more()) {
    auto wait = std::chrono::duration_cast<std::chrono::nanoseconds>(kSlice);
    if (has_deadline) {
      const auto left = deadline - Clock::now();
      if (left <= Clock::duration::zero()) break;
      if (left < wait) wait = std::chrono::duration_cast<std::chrono::nanoseconds>(left);
    }
    if (!bus.wait_readable(wait)) continue;
    CanFrame frame;
    armloop::io::ReceiveStatus status = armloop::io::ReceiveStatus::kEmpty;
    while (want_more() && (status = bus.receive(frame)) == armloop::io::ReceiveStatus::kFrame) {
      print_frame(bus, frame, options.decode);
      ++received;
    }
    if (want_more() && status == armloop::io::ReceiveStatus::kIoError) {
      std::fprintf(stderr, "armloop_can_probe: receive on %s: I/O error\n", bus.describe().c_str());
      print_counters(bus);
      return kExitFailure;
    }
  }
  print_counters(bus);
  if (!want_more() || options.count == 0) return 0;
  std::fprintf(stderr, "armloop_can_probe: stopped with %llu of %llu frames\n", received, options.count);
  return kExitFailure;
}

}  // namespace

int main(int argc, char** argv) {
  Options options;
  try {
    options = parse_options(argc, argv);
  } catch (const UsageError& e) {
    std::fprintf(stderr, "armloop_can_probe: %s\n\n%s", e.what(), kUsage);
    return kExitUsage;
  }
  std::signal(SIGINT, request_stop);
  std::signal(SIGTERM, request_stop);
  try {
    const auto bus = armloop::io::open_can_bus(armloop::io::parse_bus_spec(options.bus_spec));
    return options.command == "send" ? run_send(*bus, options) : run_dump(*bus, options);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "armloop_can_probe: %s\n", e.what());
    return kExitFailure;
  }
}
