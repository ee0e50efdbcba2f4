#include "armloop/sim/fault_injection.hpp"

#include <cmath>
#include <cstdlib>
#include <stdexcept>
#include <vector>

#include "armloop/can/odrive_protocol.hpp"

namespace armloop::sim {
namespace {

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> parts;
  size_t start = 0;
  for (size_t pos; (pos = s.find(sep, start)) != std::string::npos; start = pos + 1) {
    parts.push_back(s.substr(start, pos - start));
  }
  parts.push_back(s.substr(start));
  return parts;
}

[[noreturn]] void bad(const std::string& spec, const std::string& why) {
  throw std::invalid_argument("--inject '" + spec + "': " + why +
                              " (expected silence@T:J, nan@T:J[:COUNT], axis-error@T:J or malformed@T)");
}

}  // namespace

const char* to_string(InjectionKind kind) noexcept {
  switch (kind) {
    case InjectionKind::kSilence: return "silence";
    case InjectionKind::kNanPosition: return "nan";
    case InjectionKind::kAxisError: return "axis-error";
    case InjectionKind::kMalformedBurst: return "malformed";
  }
  return "unknown";
}

Injection parse_injection(const std::string& spec, int joints) {
  const size_t at = spec.find('@');
  if (at == std::string::npos) bad(spec, "no '@'");
  const std::string name = spec.substr(0, at);
  const std::vector<std::string> args = split(spec.substr(at + 1), ':');

  Injection inj;
  if (name == "silence") {
    inj.kind = InjectionKind::kSilence;
  } else if (name == "nan") {
    inj.kind = InjectionKind::kNanPosition;
  } else if (name == "axis-error") {
    inj.kind = InjectionKind::kAxisError;
  } else if (name == "malformed") {
    inj.kind = InjectionKind::kMalformedBurst;
  } else {
    bad(spec, "unknown fault '" + name + "'");
  }

  const bool per_joint = inj.kind != InjectionKind::kMalformedBurst;
  const size_t max_args = inj.kind == InjectionKind::kNanPosition ? 3 : per_joint ? 2 : 1;
  const size_t min_args = per_joint ? 2 : 1;
  if (args.size() < min_args || args.size() > max_args) bad(spec, "wrong number of ':' fields");

  char* end = nullptr;
  inj.time_s = std::strtod(args[0].c_str(), &end);
  if (args[0].empty() || *end != '\0' || !std::isfinite(inj.time_s) || inj.time_s < 0.0) {
    bad(spec, "time '" + args[0] + "' is not a number >= 0");
  }
  if (per_joint) {
    const long j = std::strtol(args[1].c_str(), &end, 10);
    if (args[1].empty() || *end != '\0' || j < 0 || j >= joints) {
      bad(spec, "joint '" + args[1] + "' is not 0.." + std::to_string(joints - 1));
    }
    inj.joint = static_cast<int>(j);
  }
  if (args.size() == 3) {
    const long n = std::strtol(args[2].c_str(), &end, 10);
    if (args[2].empty() || *end != '\0' || n < 1 || n > 1000000) {
      bad(spec, "count '" + args[2] + "' is not an integer 1..1000000");
    }
    inj.count = static_cast<uint32_t>(n);
  }
  return inj;
}

std::array<io::CanFrame, kMalformedBurstSize> malformed_burst(uint8_t node_id) noexcept {
  std::array<io::CanFrame, kMalformedBurstSize> burst{};
  // A valid encoder frame cut to 3 bytes and a heartbeat cut to 2: right id,
  // wrong length.
  burst[0] = can::encode(node_id, can::EncoderEstimates{});
  burst[0].dlc = 3;
  burst[1] = can::encode(node_id, can::Heartbeat{});
  burst[1].dlc = 2;
  // The same encoder id, but as a 29-bit identifier.
  burst[2] = can::encode(node_id, can::EncoderEstimates{});
  burst[2].is_extended = true;
  // A command id CAN Simple does not define.
  burst[3].id = (static_cast<uint32_t>(node_id) << 5) | 0x1F;
  burst[3].dlc = 8;
  // A bus error report, class CAN_ERR_CRTL (controller problem). Only the
  // UDP bus can carry one; SocketCAN refuses to send error frames.
  burst[4].is_error = true;
  burst[4].id = 0x004;
  burst[4].dlc = 8;
  return burst;
}

}  // namespace armloop::sim
