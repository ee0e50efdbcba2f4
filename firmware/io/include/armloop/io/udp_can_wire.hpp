// python-can's `udp_multicast` wire format: one CAN frame per UDP datagram,
// encoded as a msgpack map
//   {timestamp: float64, arbitration_id, is_extended_id, is_remote_frame,
//    is_error_frame, channel: nil, dlc, data: bin, is_fd, bitrate_switch,
//    error_state_indicator}
// which python-can turns into can.Message(check=True, **map).
//
// Written by hand on purpose, over a small msgpack subset: msgpack-c's
// unpacker allocates (zones) and this runs inside the real-time tick. Both
// functions are real-time: noexcept, no allocation, no system calls, work
// bounded by the datagram size; malformed input yields a status, never UB.
//
// Only classic CAN is carried: CAN FD datagrams (is_fd, bitrate_switch or
// error_state_indicator set) are refused, as are frames python-can's check
// would refuse (dlc > 8, id out of range, data length != dlc for data frames,
// data on a remote frame, remote and error at once).
#pragma once

#include <cstddef>
#include <cstdint>

#include "armloop/io/can_bus.hpp"

namespace armloop::io::udp_wire {

// Upper bound of an encoded frame (an extended data frame with 8 bytes is
// 164 bytes); a buffer this large never makes encode_datagram() fail.
inline constexpr size_t kMaxEncodedBytes = 192;

// Encodes `frame` into `out` exactly as python-can's pack_message() would
// (same keys, order and integer widths). Returns the number of bytes
// written, or 0 when the frame is not a well-formed classic CAN frame or
// `capacity` is too small. `timestamp_s` is informational: python-can
// receivers replace it with their receive time.
size_t encode_datagram(const CanFrame& frame, double timestamp_s, uint8_t* out,
                       size_t capacity) noexcept;

enum class WireStatus : uint8_t {
  kOk = 0,
  kTruncated,       // the datagram ends inside a value
  kMalformed,       // not a msgpack map of the expected value types, or trailing bytes
  kMissingField,    // a frame-defining key is absent
  kNotClassicCan,   // a CAN FD frame
  kInvalidFrame,    // well-typed, but not a valid classic CAN frame
};

// Decodes one datagram. `out` and `timestamp_s` are written only on kOk.
// Keys other than the frame-defining ones (channel, is_rx, anything new)
// are skipped whatever their type. Required: arbitration_id, is_extended_id,
// is_remote_frame, is_error_frame, dlc, data; optional: timestamp (0.0),
// is_fd, bitrate_switch, error_state_indicator (false). A repeated key takes
// its last value, as in Python's msgpack.unpackb.
WireStatus decode_datagram(const uint8_t* data, size_t size, CanFrame& out,
                           double& timestamp_s) noexcept;

const char* to_string(WireStatus status) noexcept;

}  // namespace armloop::io::udp_wire
