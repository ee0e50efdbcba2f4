// CAN bus abstraction shared by the firmware and the simulator.
//
// Two backends sit behind CanBus:
//   - SocketCanBus: AF_CAN raw socket (real buses, vcan), kernel filters,
//     error frames. Needs a kernel with CAN support.
//   - UdpCanBus: CAN frames carried over UDP multicast in python-can's
//     `udp_multicast` wire format (one msgpack map per datagram), so
//     `python -m can.viewer -i udp_multicast -c 239.74.163.2` and can.Logger
//     see the same bus. Defaults keep the traffic on this machine (TTL 0,
//     loopback interface).
//
// Error style: open_can_bus() runs at set-up and throws std::runtime_error
// with a message naming the backend and the cause. send()/receive() are the
// real-time calls: noexcept, non-blocking, no allocation; they report through
// their return value and the counters, never by throwing or logging.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace armloop::io {

// One classic CAN 2.0 frame. Mirrors struct can_frame / can.Message.
struct CanFrame {
  uint32_t id = 0;           // 11-bit (or 29-bit when is_extended) identifier
  uint8_t dlc = 0;           // data length code, 0..8
  bool is_extended = false;  // 29-bit identifier
  bool is_remote = false;    // RTR request (no data)
  bool is_error = false;     // error frame reported by the controller/kernel
  std::array<uint8_t, 8> data{};
};

// Accept a frame when (frame_id & mask) == (id & mask), where frame_id is
// the frame's id with kCanEffFlag set for extended and kCanRtrFlag for remote
// frames, exactly as SocketCAN's CAN_RAW_FILTER matches; an empty filter list
// accepts everything. As on SocketCAN with every error class enabled
// (CAN_RAW_ERR_FILTER), error frames bypass the filters and always arrive.
// So {make_id(n, cmd), kCanSffMask | kCanEffFlag | kCanRtrFlag} accepts only
// 11-bit data frames with that id.
struct CanFilter {
  uint32_t id = 0;
  uint32_t mask = 0;
};

// Id flag and mask bits for CanFilter, equal to <linux/can.h>'s CAN_EFF_FLAG,
// CAN_RTR_FLAG, CAN_SFF_MASK and CAN_EFF_MASK.
inline constexpr uint32_t kCanEffFlag = 0x80000000u;
inline constexpr uint32_t kCanRtrFlag = 0x40000000u;
inline constexpr uint32_t kCanSffMask = 0x000007FFu;
inline constexpr uint32_t kCanEffMask = 0x1FFFFFFFu;

// Monotonic counters of one bus endpoint. Read them from the thread that
// owns the bus (the loop), or copy them out once it has stopped.
struct BusCounters {
  uint64_t tx_frames = 0;        // frames handed to the kernel
  uint64_t tx_data_bytes = 0;    // sum of DLCs sent (for bus-load estimates)
  uint64_t tx_failed = 0;        // send() calls that returned a failure
  uint64_t rx_frames = 0;        // well-formed frames returned by receive() (error frames included)
  uint64_t rx_filtered = 0;      // well-formed frames dropped by user-space filters (UDP only;
                                 // SocketCAN filters in the kernel, which does not count)
  uint64_t rx_malformed = 0;     // datagrams/frames that could not be decoded
  uint64_t rx_error_frames = 0;  // error frames returned by receive() (also in rx_frames)
};

enum class SendStatus : uint8_t {
  kOk = 0,
  kWouldBlock,   // kernel buffer full; frame not sent
  kInvalid,      // dlc > 8, id out of range, RTR and error at once, or an error
                 // frame on SocketCAN (only controllers report those); frame not sent
  kIoError,      // other socket error; frame not sent
};

enum class ReceiveStatus : uint8_t {
  kFrame = 0,    // `out` holds a frame
  kEmpty,        // nothing (more) to read right now
  kIoError,      // socket error; try again later
};

class CanBus {
 public:
  virtual ~CanBus() = default;
  CanBus(const CanBus&) = delete;
  CanBus& operator=(const CanBus&) = delete;

  // Non-blocking send of one frame.
  virtual SendStatus send(const CanFrame& frame) noexcept = 0;

  // Non-blocking receive. Malformed input and frames rejected by the filters
  // are counted and skipped inside the call, so kFrame always means a valid
  // frame and kEmpty means the socket is drained.
  virtual ReceiveStatus receive(CanFrame& out) noexcept = 0;

  // Waits until a frame may be readable or the timeout passes. Used by the
  // lockstep loop, which is driven by the bus. Returns true when readable.
  virtual bool wait_readable(std::chrono::nanoseconds timeout) noexcept = 0;

  // Replaces the acceptance filters (set-up only: may allocate or throw).
  virtual void set_filters(const std::vector<CanFilter>& filters) = 0;

  virtual const BusCounters& counters() const noexcept = 0;

  // Human-readable description for logs, e.g. "udp://239.74.163.2:43113".
  virtual std::string describe() const = 0;

 protected:
  CanBus() = default;
};

enum class BusKind : uint8_t { kUdp, kSocketCan };

struct BusConfig {
  BusKind kind = BusKind::kUdp;
  // SocketCAN interface name.
  std::string interface = "vcan0";
  // UDP multicast group, port and the address of the interface to use.
  // python-can's udp_multicast IPv4 default group and port.
  std::string group = "239.74.163.2";
  uint16_t port = 43113;
  std::string interface_address = "127.0.0.1";
  // IP_MULTICAST_TTL: 0 keeps every datagram on this host.
  int ttl = 0;
  // SO_RCVBUF request in bytes (lockstep runs burst thousands of frames/s).
  int receive_buffer_bytes = 1 << 21;
  // wait_readable() polls without sleeping for up to this long before it
  // blocks (0 = never spin). Lockstep runs set it; see socket_wait.hpp.
  int64_t busy_poll_ns = 0;
};

// What lockstep processes spin before blocking: longer than one step's
// round trip through the other process (~20-50 us here), short enough that
// an idle bus costs little.
inline constexpr int64_t kLockstepBusyPollNs = 200'000;

// Parses "udp", "udp://GROUP:PORT", "socketcan", "socketcan://IFACE" into a
// BusConfig (other fields keep their defaults). Throws std::invalid_argument.
BusConfig parse_bus_spec(const std::string& spec);

// Opens a bus endpoint. Throws std::runtime_error with a clear reason, e.g.
// "SocketCAN: this kernel has no AF_CAN support (socket: Address family not
// supported by protocol)".
std::unique_ptr<CanBus> open_can_bus(const BusConfig& config);

// The counters as one JSON object, for the binaries' stats files (set-up
// and reporting code only: allocates).
std::string to_json(const BusCounters& counters);

// True when this kernel can create AF_CAN raw sockets; `why_not` gets the
// reason when it cannot (used by tests to skip with a printed reason).
bool socketcan_available(std::string* why_not);

// Nominal bits on the wire of one classic CAN frame with an 11-bit id and
// `dlc` data bytes, without bit stuffing: SOF..EOF (44 + 8*dlc) plus the
// 3-bit interframe space. The worst case with stuffing adds
// floor((34 + 8*dlc - 1) / 4) bits.
constexpr uint32_t can_frame_bits_nominal(uint8_t dlc) { return 47u + 8u * dlc; }
constexpr uint32_t can_frame_bits_worst_case(uint8_t dlc) {
  return can_frame_bits_nominal(dlc) + (34u + 8u * dlc - 1u) / 4u;
}

}  // namespace armloop::io
