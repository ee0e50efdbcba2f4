#include "udp_can_bus.hpp"

#include <arpa/inet.h>
#include <sys/socket.h>

#include <cerrno>
#include <ctime>
#include <stdexcept>

#include "armloop/io/udp_can_wire.hpp"
#include "can_frame_rules.hpp"
#include "socket_setup.hpp"
#include "socket_wait.hpp"

namespace armloop::io {
namespace {

sockaddr_in ipv4_address(const in_addr& address, uint16_t port) {
  sockaddr_in out{};
  out.sin_family = AF_INET;
  out.sin_addr = address;
  out.sin_port = htons(port);
  return out;
}

// Seconds since the epoch, the timestamp python-can puts in its datagrams.
// clock_gettime(CLOCK_REALTIME) is served by the vDSO: no system call.
double wall_clock_s() noexcept {
  timespec now{};
  ::clock_gettime(CLOCK_REALTIME, &now);
  return static_cast<double>(now.tv_sec) + static_cast<double>(now.tv_nsec) * 1e-9;
}

}  // namespace

UdpCanBus::UdpCanBus(const BusConfig& config)
    : name_("udp://" + config.group + ":" + std::to_string(config.port)),
      busy_poll_ns_(config.busy_poll_ns) {
  const std::string bus = "UDP CAN bus " + config.group + ":" + std::to_string(config.port);

  in_addr group{};
  if (::inet_pton(AF_INET, config.group.c_str(), &group) != 1 || !IN_MULTICAST(ntohl(group.s_addr))) {
    throw std::runtime_error(bus + ": '" + config.group +
                             "' is not an IPv4 multicast group (224.0.0.0/4)");
  }
  in_addr interface{};
  if (::inet_pton(AF_INET, config.interface_address.c_str(), &interface) != 1) {
    throw std::runtime_error(bus + ": interface address '" + config.interface_address +
                             "' is not an IPv4 address");
  }
  if (config.ttl < 0 || config.ttl > 255) {
    throw std::runtime_error(bus + ": ttl " + std::to_string(config.ttl) + " is outside 0..255");
  }
  const sockaddr_in destination = ipv4_address(group, config.port);

  // Receive side: bound to the group (not INADDR_ANY) so only this bus's
  // datagrams arrive, shared with every other process on the bus.
  rx_ = UniqueFd(::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0));
  if (rx_.get() < 0) throw_errno(bus, "socket(AF_INET, SOCK_DGRAM)");
  set_option(rx_.get(), SOL_SOCKET, SO_REUSEADDR, 1, bus, "SO_REUSEADDR");
  set_option(rx_.get(), SOL_SOCKET, SO_REUSEPORT, 1, bus, "SO_REUSEPORT");
  set_receive_buffer(rx_.get(), config.receive_buffer_bytes, bus);
  if (::bind(rx_.get(), reinterpret_cast<const sockaddr*>(&destination), sizeof destination) != 0) {
    throw_errno(bus, "bind");
  }
  ip_mreq membership{};
  membership.imr_multiaddr = group;
  membership.imr_interface = interface;
  set_option(rx_.get(), IPPROTO_IP, IP_ADD_MEMBERSHIP, membership, bus,
             ("IP_ADD_MEMBERSHIP on " + config.interface_address + ", is that interface up?").c_str());

  // Send side: a socket of its own, so its address marks our own datagrams.
  tx_ = UniqueFd(::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0));
  if (tx_.get() < 0) throw_errno(bus, "socket(AF_INET, SOCK_DGRAM)");
  set_option(tx_.get(), IPPROTO_IP, IP_MULTICAST_TTL, config.ttl, bus, "IP_MULTICAST_TTL");
  if (::setsockopt(tx_.get(), IPPROTO_IP, IP_MULTICAST_IF, &interface, sizeof interface) != 0) {
    // qemu-user 7.2 (Debian 12; the aarch64 binary under emulation) does not
    // translate IP_MULTICAST_IF. Binding the source address is Linux's
    // equivalent: a multicast route lookup with a source address and no
    // interface goes out the interface that owns that address.
    if (errno != ENOPROTOOPT) throw_errno(bus, "setsockopt(IP_MULTICAST_IF " + config.interface_address + ")");
    const sockaddr_in source = ipv4_address(interface, 0);
    if (::bind(tx_.get(), reinterpret_cast<const sockaddr*>(&source), sizeof source) != 0) {
      throw_errno(bus, "bind to " + config.interface_address + " (IP_MULTICAST_IF unsupported)");
    }
  }
  set_option(tx_.get(), IPPROTO_IP, IP_MULTICAST_LOOP, 1, bus, "IP_MULTICAST_LOOP");
  // connect() fixes the source address and port now (not at the first
  // send), so getsockname() can tell our own datagrams from the others.
  if (::connect(tx_.get(), reinterpret_cast<const sockaddr*>(&destination), sizeof destination) != 0) {
    throw_errno(bus, "connect (no multicast route via " + config.interface_address + "?)");
  }
  socklen_t length = sizeof tx_address_;
  if (::getsockname(tx_.get(), reinterpret_cast<sockaddr*>(&tx_address_), &length) != 0) {
    throw_errno(bus, "getsockname");
  }
}

// Real-time: noexcept, no allocation; one send() system call.
SendStatus UdpCanBus::send(const CanFrame& frame) noexcept {
  std::array<uint8_t, udp_wire::kMaxEncodedBytes> datagram;
  const size_t size = udp_wire::encode_datagram(frame, wall_clock_s(), datagram.data(), datagram.size());
  if (size == 0) {
    ++counters_.tx_failed;
    return SendStatus::kInvalid;
  }
  ssize_t sent = 0;
  do {
    sent = ::send(tx_.get(), datagram.data(), size, 0);
  } while (sent < 0 && errno == EINTR);
  if (sent == static_cast<ssize_t>(size)) {
    ++counters_.tx_frames;
    counters_.tx_data_bytes += frame.dlc;
    return SendStatus::kOk;
  }
  ++counters_.tx_failed;
  if (sent < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS)) {
    return SendStatus::kWouldBlock;
  }
  return SendStatus::kIoError;
}

bool UdpCanBus::is_own(const sockaddr_in& source) const noexcept {
  return source.sin_port == tx_address_.sin_port && source.sin_addr.s_addr == tx_address_.sin_addr.s_addr;
}

// Real-time: noexcept, no allocation; recvfrom() until a frame or EAGAIN.
ReceiveStatus UdpCanBus::receive(CanFrame& out) noexcept {
  for (;;) {
    sockaddr_in source{};
    socklen_t source_length = sizeof source;
    // MSG_TRUNC: the result is the datagram's real size, so an oversized
    // one is recognised instead of being decoded from its first 4 KiB.
    const ssize_t size = ::recvfrom(rx_.get(), rx_buffer_.data(), rx_buffer_.size(), MSG_TRUNC,
                                    reinterpret_cast<sockaddr*>(&source), &source_length);
    if (size < 0) {
      if (errno == EINTR) continue;
      return errno == EAGAIN || errno == EWOULDBLOCK ? ReceiveStatus::kEmpty : ReceiveStatus::kIoError;
    }
    if (is_own(source)) continue;  // a CAN node does not receive its own frames

    CanFrame frame;
    double sender_timestamp_s = 0.0;
    if (static_cast<size_t>(size) > rx_buffer_.size() ||
        udp_wire::decode_datagram(rx_buffer_.data(), static_cast<size_t>(size), frame, sender_timestamp_s) !=
            udp_wire::WireStatus::kOk) {
      ++counters_.rx_malformed;
      continue;
    }
    if (!passes_filters(filters_, frame)) {
      ++counters_.rx_filtered;
      continue;
    }
    ++counters_.rx_frames;
    if (frame.is_error) ++counters_.rx_error_frames;
    out = frame;
    return ReceiveStatus::kFrame;
  }
}

bool UdpCanBus::wait_readable(std::chrono::nanoseconds timeout) noexcept {
  return wait_socket_readable(rx_.get(), timeout, busy_poll_ns_);
}

void UdpCanBus::set_filters(const std::vector<CanFilter>& filters) { filters_ = filters; }

}  // namespace armloop::io
