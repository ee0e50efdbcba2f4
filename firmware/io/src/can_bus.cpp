// Choosing a backend: bus specs ("udp://239.74.163.2:43113") and the factory.
#include "armloop/io/can_bus.hpp"

#include <arpa/inet.h>

#include <stdexcept>
#include <string>

#include "socketcan_bus.hpp"
#include "udp_can_bus.hpp"

namespace armloop::io {
namespace {

constexpr const char* kSpecGrammar = "expected udp, udp://GROUP:PORT, socketcan or socketcan://IFACE";

[[noreturn]] void bad_spec(const std::string& spec, const std::string& why) {
  throw std::invalid_argument("bus spec '" + spec + "': " + why);
}

bool starts_with(const std::string& text, const std::string& prefix) {
  return text.compare(0, prefix.size(), prefix) == 0;
}

uint16_t parse_port(const std::string& spec, const std::string& text) {
  if (text.empty() || text.size() > 5 || text.find_first_not_of("0123456789") != std::string::npos) {
    bad_spec(spec, "port '" + text + "' is not a number in 1..65535");
  }
  const unsigned long port = std::stoul(text);
  if (port == 0 || port > 65535) bad_spec(spec, "port " + text + " is outside 1..65535");
  return static_cast<uint16_t>(port);
}

void parse_udp_address(const std::string& spec, const std::string& address, BusConfig& config) {
  const size_t colon = address.rfind(':');
  if (colon == std::string::npos) bad_spec(spec, "missing ':PORT' (" + std::string(kSpecGrammar) + ")");
  config.group = address.substr(0, colon);
  config.port = parse_port(spec, address.substr(colon + 1));
  in_addr group{};
  if (::inet_pton(AF_INET, config.group.c_str(), &group) != 1 || !IN_MULTICAST(ntohl(group.s_addr))) {
    bad_spec(spec, "'" + config.group + "' is not an IPv4 multicast group (224.0.0.0/4)");
  }
}

}  // namespace

BusConfig parse_bus_spec(const std::string& spec) {
  static const std::string kUdpScheme = "udp://";
  static const std::string kSocketCanScheme = "socketcan://";
  BusConfig config;
  if (spec == "udp") {
    config.kind = BusKind::kUdp;
  } else if (starts_with(spec, kUdpScheme)) {
    config.kind = BusKind::kUdp;
    parse_udp_address(spec, spec.substr(kUdpScheme.size()), config);
  } else if (spec == "socketcan") {
    config.kind = BusKind::kSocketCan;
  } else if (starts_with(spec, kSocketCanScheme)) {
    config.kind = BusKind::kSocketCan;
    config.interface = spec.substr(kSocketCanScheme.size());
    if (config.interface.empty()) bad_spec(spec, "missing interface name");
  } else {
    bad_spec(spec, kSpecGrammar);
  }
  return config;
}

std::string to_json(const BusCounters& c) {
  return "{\"tx_frames\": " + std::to_string(c.tx_frames) +
         ", \"tx_data_bytes\": " + std::to_string(c.tx_data_bytes) +
         ", \"tx_failed\": " + std::to_string(c.tx_failed) +
         ", \"rx_frames\": " + std::to_string(c.rx_frames) +
         ", \"rx_filtered\": " + std::to_string(c.rx_filtered) +
         ", \"rx_malformed\": " + std::to_string(c.rx_malformed) +
         ", \"rx_error_frames\": " + std::to_string(c.rx_error_frames) + "}";
}

std::unique_ptr<CanBus> open_can_bus(const BusConfig& config) {
  switch (config.kind) {
    case BusKind::kUdp: return std::make_unique<UdpCanBus>(config);
    case BusKind::kSocketCan: return std::make_unique<SocketCanBus>(config);
  }
  throw std::invalid_argument("open_can_bus: unknown bus kind");
}

}  // namespace armloop::io
