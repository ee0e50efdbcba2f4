#include "socketcan_bus.hpp"

#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

#include "can_frame_rules.hpp"
#include "socket_setup.hpp"
#include "socket_wait.hpp"

namespace armloop::io {

static_assert(kCanEffFlag == CAN_EFF_FLAG && kCanRtrFlag == CAN_RTR_FLAG);
static_assert(kCanSffMask == CAN_SFF_MASK && kCanEffMask == CAN_EFF_MASK);
static_assert(kClassicCanMaxDlc == CAN_MAX_DLEN);

namespace {

int open_can_raw_socket() noexcept {
  return ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
}

}  // namespace

bool socketcan_available(std::string* why_not) {
  const UniqueFd probe(open_can_raw_socket());
  if (probe.get() >= 0) return true;
  if (why_not != nullptr) {
    *why_not = std::string("socket(PF_CAN, SOCK_RAW, CAN_RAW): ") + std::strerror(errno);
  }
  return false;
}

SocketCanBus::SocketCanBus(const BusConfig& config)
    : name_("socketcan://" + config.interface),
      setup_context_("SocketCAN " + config.interface),
      busy_poll_ns_(config.busy_poll_ns) {
  if (config.interface.empty() || config.interface.size() >= IFNAMSIZ) {
    throw std::runtime_error(setup_context_ + ": an interface name has 1 to " +
                             std::to_string(IFNAMSIZ - 1) + " characters");
  }
  socket_ = UniqueFd(open_can_raw_socket());
  if (socket_.get() < 0) {
    if (errno == EAFNOSUPPORT) {
      throw std::runtime_error(std::string("SocketCAN: this kernel has no AF_CAN support (socket: ") +
                               std::strerror(errno) + ")");
    }
    throw_errno(setup_context_, "socket(PF_CAN, SOCK_RAW, CAN_RAW)");
  }

  ifreq interface{};
  std::memcpy(interface.ifr_name, config.interface.c_str(), config.interface.size() + 1);
  if (::ioctl(socket_.get(), SIOCGIFINDEX, &interface) != 0) {
    throw_errno(setup_context_, "no such CAN interface (ioctl SIOCGIFINDEX; for a virtual bus: "
                                "ip link add dev " + config.interface + " type vcan && ip link set up " +
                                config.interface + ")");
  }
  const can_err_mask_t every_error_class = CAN_ERR_MASK;
  set_option(socket_.get(), SOL_CAN_RAW, CAN_RAW_ERR_FILTER, every_error_class, setup_context_,
             "CAN_RAW_ERR_FILTER");
  set_receive_buffer(socket_.get(), config.receive_buffer_bytes, setup_context_);

  sockaddr_can address{};
  address.can_family = AF_CAN;
  address.can_ifindex = interface.ifr_ifindex;
  if (::bind(socket_.get(), reinterpret_cast<const sockaddr*>(&address), sizeof address) != 0) {
    throw_errno(setup_context_, "bind");
  }
}

// Real-time: noexcept, no allocation; one write() system call.
SendStatus SocketCanBus::send(const CanFrame& frame) noexcept {
  if (!is_well_formed(frame) || frame.is_error) {
    ++counters_.tx_failed;
    return SendStatus::kInvalid;
  }
  can_frame raw{};
  raw.can_id = frame.id | (frame.is_extended ? CAN_EFF_FLAG : 0u) | (frame.is_remote ? CAN_RTR_FLAG : 0u);
  raw.len = frame.dlc;
  if (!frame.is_remote) std::memcpy(raw.data, frame.data.data(), frame.dlc);

  ssize_t written = 0;
  do {
    written = ::write(socket_.get(), &raw, sizeof raw);
  } while (written < 0 && errno == EINTR);
  if (written == static_cast<ssize_t>(sizeof raw)) {
    ++counters_.tx_frames;
    counters_.tx_data_bytes += frame.dlc;
    return SendStatus::kOk;
  }
  ++counters_.tx_failed;
  // ENOBUFS is how a full CAN transmit queue reports itself.
  if (written < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS)) {
    return SendStatus::kWouldBlock;
  }
  return SendStatus::kIoError;
}

// Real-time: noexcept, no allocation; read() until a frame or EAGAIN.
ReceiveStatus SocketCanBus::receive(CanFrame& out) noexcept {
  for (;;) {
    can_frame raw{};
    const ssize_t size = ::read(socket_.get(), &raw, sizeof raw);
    if (size < 0) {
      if (errno == EINTR) continue;
      return errno == EAGAIN || errno == EWOULDBLOCK ? ReceiveStatus::kEmpty : ReceiveStatus::kIoError;
    }
    if (size != static_cast<ssize_t>(sizeof raw) || raw.len > CAN_MAX_DLEN) {
      ++counters_.rx_malformed;
      continue;
    }
    CanFrame frame;
    frame.is_error = (raw.can_id & CAN_ERR_FLAG) != 0;
    frame.is_extended = (raw.can_id & CAN_EFF_FLAG) != 0;
    frame.is_remote = !frame.is_error && (raw.can_id & CAN_RTR_FLAG) != 0;
    frame.id = raw.can_id & (frame.is_error ? CAN_ERR_MASK : frame.is_extended ? CAN_EFF_MASK : CAN_SFF_MASK);
    frame.dlc = raw.len;
    if (!frame.is_remote) std::memcpy(frame.data.data(), raw.data, raw.len);
    ++counters_.rx_frames;
    if (frame.is_error) ++counters_.rx_error_frames;
    out = frame;
    return ReceiveStatus::kFrame;
  }
}

bool SocketCanBus::wait_readable(std::chrono::nanoseconds timeout) noexcept {
  return wait_socket_readable(socket_.get(), timeout, busy_poll_ns_);
}

void SocketCanBus::set_filters(const std::vector<CanFilter>& filters) {
  // No filter means "accept everything"; the kernel reads an empty
  // CAN_RAW_FILTER list as "accept nothing", so pass the match-all filter.
  std::vector<can_filter> raw;
  for (const CanFilter& filter : filters) raw.push_back(can_filter{filter.id, filter.mask});
  if (raw.empty()) raw.push_back(can_filter{0, 0});
  if (::setsockopt(socket_.get(), SOL_CAN_RAW, CAN_RAW_FILTER, raw.data(),
                   static_cast<socklen_t>(raw.size() * sizeof(can_filter))) != 0) {
    throw_errno(setup_context_, "setsockopt(CAN_RAW_FILTER)");
  }
}

}  // namespace armloop::io
