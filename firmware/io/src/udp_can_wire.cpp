#include "armloop/io/udp_can_wire.hpp"

#include <string_view>

#include "can_frame_rules.hpp"
#include "msgpack_subset.hpp"

namespace armloop::io::udp_wire {
namespace {

using namespace std::string_view_literals;

// python-can's pack_message() keys, in its order.
constexpr std::string_view kTimestamp = "timestamp"sv;
constexpr std::string_view kArbitrationId = "arbitration_id"sv;
constexpr std::string_view kIsExtendedId = "is_extended_id"sv;
constexpr std::string_view kIsRemoteFrame = "is_remote_frame"sv;
constexpr std::string_view kIsErrorFrame = "is_error_frame"sv;
constexpr std::string_view kChannel = "channel"sv;
constexpr std::string_view kDlc = "dlc"sv;
constexpr std::string_view kData = "data"sv;
constexpr std::string_view kIsFd = "is_fd"sv;
constexpr std::string_view kBitrateSwitch = "bitrate_switch"sv;
constexpr std::string_view kErrorStateIndicator = "error_state_indicator"sv;
constexpr uint32_t kKeyCount = 11;

// Bits of the frame-defining keys seen so far.
enum Seen : uint32_t {
  kSeenId = 1u << 0,
  kSeenExtended = 1u << 1,
  kSeenRemote = 1u << 2,
  kSeenError = 1u << 3,
  kSeenDlc = 1u << 4,
  kSeenData = 1u << 5,
};
constexpr uint32_t kAllRequired = kSeenId | kSeenExtended | kSeenRemote | kSeenError | kSeenDlc | kSeenData;

// The fields of one datagram as read, before the frame rules are applied.
struct Fields {
  double timestamp_s = 0.0;
  uint64_t arbitration_id = 0;
  uint64_t dlc = 0;
  const uint8_t* data = nullptr;
  uint32_t data_length = 0;
  bool is_extended = false;
  bool is_remote = false;
  bool is_error = false;
  bool is_fd = false;
  bool bitrate_switch = false;
  bool error_state_indicator = false;
  uint32_t seen = 0;
};

WireStatus from(msgpack::ReadStatus status) noexcept {
  switch (status) {
    case msgpack::ReadStatus::kOk: return WireStatus::kOk;
    case msgpack::ReadStatus::kTruncated: return WireStatus::kTruncated;
    case msgpack::ReadStatus::kWrongType: return WireStatus::kMalformed;
  }
  return WireStatus::kMalformed;
}

// Reads the value of `key` into `fields` (or skips it when the key is not
// frame-defining).
msgpack::ReadStatus read_value(std::string_view key, msgpack::Reader& in, Fields& fields) noexcept {
  if (key == kArbitrationId) {
    fields.seen |= kSeenId;
    return in.unsigned_int(fields.arbitration_id);
  }
  if (key == kIsExtendedId) {
    fields.seen |= kSeenExtended;
    return in.boolean(fields.is_extended);
  }
  if (key == kIsRemoteFrame) {
    fields.seen |= kSeenRemote;
    return in.boolean(fields.is_remote);
  }
  if (key == kIsErrorFrame) {
    fields.seen |= kSeenError;
    return in.boolean(fields.is_error);
  }
  if (key == kDlc) {
    fields.seen |= kSeenDlc;
    return in.unsigned_int(fields.dlc);
  }
  if (key == kData) {
    fields.seen |= kSeenData;
    return in.bin(fields.data, fields.data_length);
  }
  if (key == kTimestamp) return in.number(fields.timestamp_s);
  if (key == kIsFd) return in.boolean(fields.is_fd);
  if (key == kBitrateSwitch) return in.boolean(fields.bitrate_switch);
  if (key == kErrorStateIndicator) return in.boolean(fields.error_state_indicator);
  return in.skip();  // channel, is_rx, anything a later python-can adds
}

// python-can's Message._check() for classic CAN, plus our 8-byte limit.
WireStatus check_frame(const Fields& f) noexcept {
  if (f.is_fd || f.bitrate_switch || f.error_state_indicator) return WireStatus::kNotClassicCan;
  if (f.dlc > kClassicCanMaxDlc) return WireStatus::kInvalidFrame;
  if (f.arbitration_id > (f.is_extended ? kCanEffMask : kCanSffMask)) return WireStatus::kInvalidFrame;
  if (f.is_remote && (f.is_error || f.data_length != 0)) return WireStatus::kInvalidFrame;
  if (!f.is_remote && f.data_length != f.dlc) return WireStatus::kInvalidFrame;
  return WireStatus::kOk;
}

}  // namespace

// Real-time: noexcept, no allocation, no system calls.
size_t encode_datagram(const CanFrame& frame, double timestamp_s, uint8_t* out,
                       size_t capacity) noexcept {
  if (!is_well_formed(frame)) return 0;
  msgpack::Writer w(out, capacity);
  w.map_header(kKeyCount);
  w.str(kTimestamp);
  w.float64(timestamp_s);
  w.str(kArbitrationId);
  w.unsigned_int(frame.id);
  w.str(kIsExtendedId);
  w.boolean(frame.is_extended);
  w.str(kIsRemoteFrame);
  w.boolean(frame.is_remote);
  w.str(kIsErrorFrame);
  w.boolean(frame.is_error);
  w.str(kChannel);
  w.nil();
  w.str(kDlc);
  w.unsigned_int(frame.dlc);
  w.str(kData);
  w.bin(frame.data.data(), frame.is_remote ? 0 : frame.dlc);  // RTR frames carry no data
  w.str(kIsFd);
  w.boolean(false);
  w.str(kBitrateSwitch);
  w.boolean(false);
  w.str(kErrorStateIndicator);
  w.boolean(false);
  return w.ok() ? w.size() : 0;
}

// Real-time: noexcept, no allocation, no system calls; work bounded by `size`.
WireStatus decode_datagram(const uint8_t* data, size_t size, CanFrame& out,
                           double& timestamp_s) noexcept {
  msgpack::Reader in(data, size);
  uint32_t entries = 0;
  if (auto s = in.map_header(entries); s != msgpack::ReadStatus::kOk) return from(s);

  Fields fields;
  // Each entry consumes at least two bytes, so this ends within size / 2
  // iterations however large `entries` claims to be.
  for (uint32_t i = 0; i < entries; ++i) {
    std::string_view key;
    if (auto s = in.str(key); s != msgpack::ReadStatus::kOk) return from(s);
    if (auto s = read_value(key, in, fields); s != msgpack::ReadStatus::kOk) return from(s);
  }
  if (in.remaining() != 0) return WireStatus::kMalformed;  // Python raises ExtraData too
  if ((fields.seen & kAllRequired) != kAllRequired) return WireStatus::kMissingField;
  if (auto s = check_frame(fields); s != WireStatus::kOk) return s;

  CanFrame frame;
  frame.id = static_cast<uint32_t>(fields.arbitration_id);
  frame.dlc = static_cast<uint8_t>(fields.dlc);
  frame.is_extended = fields.is_extended;
  frame.is_remote = fields.is_remote;
  frame.is_error = fields.is_error;
  for (uint32_t i = 0; i < fields.data_length; ++i) frame.data[i] = fields.data[i];
  out = frame;
  timestamp_s = fields.timestamp_s;
  return WireStatus::kOk;
}

const char* to_string(WireStatus status) noexcept {
  switch (status) {
    case WireStatus::kOk: return "ok";
    case WireStatus::kTruncated: return "truncated";
    case WireStatus::kMalformed: return "malformed";
    case WireStatus::kMissingField: return "missing_field";
    case WireStatus::kNotClassicCan: return "not_classic_can";
    case WireStatus::kInvalidFrame: return "invalid_frame";
  }
  return "unknown";
}

}  // namespace armloop::io::udp_wire
