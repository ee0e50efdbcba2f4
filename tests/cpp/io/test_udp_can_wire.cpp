// python-can udp_multicast wire codec: byte-exact against python-can's own
// datagrams, round trips, and hostile input (no crash, no allocation).
#include <gtest/gtest.h>

#include <array>
#include <cstring>
#include <random>
#include <utility>
#include <string>
#include <vector>

#include "armloop/io/udp_can_wire.hpp"
#include "can_frames.hpp"
#include "malloc_guard.hpp"
#include "python_can_datagrams.hpp"

namespace armloop::io::udp_wire {
namespace {

using Bytes = std::vector<uint8_t>;
using armloop::testing::make_frame;

Bytes from_hex(const char* hex) {
  Bytes out;
  for (size_t i = 0; hex[i] != '\0' && hex[i + 1] != '\0'; i += 2) {
    out.push_back(static_cast<uint8_t>(std::stoi(std::string(hex + i, 2), nullptr, 16)));
  }
  return out;
}

void expect_same(const CanFrame& a, const CanFrame& b) {
  EXPECT_EQ(a.id, b.id);
  EXPECT_EQ(a.dlc, b.dlc);
  EXPECT_EQ(a.is_extended, b.is_extended);
  EXPECT_EQ(a.is_remote, b.is_remote);
  EXPECT_EQ(a.is_error, b.is_error);
  EXPECT_EQ(a.data, b.data);
}

// Decoded input is first copied to the very end of this buffer, so any read
// past the datagram runs off a global, which the asan preset reports.
uint8_t g_input[1 << 18];

const uint8_t* at_buffer_end(const uint8_t* bytes, size_t size) {
  uint8_t* start = g_input + sizeof g_input - size;
  if (size > 0) std::memcpy(start, bytes, size);
  return start;
}

WireStatus decode_bytes(const Bytes& bytes, CanFrame* frame = nullptr) {
  CanFrame out;
  double timestamp = 0.0;
  const WireStatus s = decode_datagram(at_buffer_end(bytes.data(), bytes.size()), bytes.size(), out, timestamp);
  if (frame != nullptr) *frame = out;
  return s;
}

struct Golden {
  const char* name;
  const char* hex;
  double timestamp;
  CanFrame frame;
};

std::vector<Golden> goldens() {
  CanFrame remote;
  remote.id = 0x001;
  remote.dlc = 8;
  remote.is_remote = true;
  CanFrame error = make_frame(0x004, {0, 4, 0, 0, 0, 0, 0, 0});
  error.is_error = true;
  return {
      {"encoder", test_data::kEncoderEstimates, 1700000000.25,
       make_frame(0x029, {0x00, 0x00, 0xC0, 0x3F, 0x00, 0x00, 0x10, 0xC0})},
      {"remote", test_data::kRemote, 0.0, remote},
      {"extended", test_data::kExtended, 12.5, make_frame(0x18DAF110, {1, 2, 3}, true)},
      {"error", test_data::kErrorFrame, 3.0, error},
      {"max standard id", test_data::kMaxStandardIdNoData, 0.0, make_frame(0x7FF, {})},
  };
}

// ---- python-can compatibility

TEST(UdpWire, DecodesPythonCanDatagrams) {
  for (const Golden& g : goldens()) {
    SCOPED_TRACE(g.name);
    const Bytes bytes = from_hex(g.hex);
    CanFrame frame;
    double timestamp = -1.0;
    ASSERT_EQ(decode_datagram(bytes.data(), bytes.size(), frame, timestamp), WireStatus::kOk);
    expect_same(frame, g.frame);
    EXPECT_EQ(timestamp, g.timestamp);
  }
}

TEST(UdpWire, EncodesByteForByteLikePythonCan) {
  for (const Golden& g : goldens()) {
    SCOPED_TRACE(g.name);
    std::array<uint8_t, kMaxEncodedBytes> out{};
    const size_t size = encode_datagram(g.frame, g.timestamp, out.data(), out.size());
    EXPECT_EQ(Bytes(out.begin(), out.begin() + static_cast<long>(size)), from_hex(g.hex));
  }
}

TEST(UdpWire, SkipsKeysItDoesNotUse) {
  CanFrame frame;
  EXPECT_EQ(decode_bytes(from_hex(test_data::kWithChannel), &frame), WireStatus::kOk);  // channel: 'vcan0'
  expect_same(frame, make_frame(0x123, {0xAA}));
  EXPECT_EQ(decode_bytes(from_hex(test_data::kExtraKeys), &frame), WireStatus::kOk);  // nested map, ext type
  expect_same(frame, make_frame(0x029, {1, 2, 3, 4}));
}

TEST(UdpWire, AcceptsEveryNumberEncoding) {
  const CanFrame base = make_frame(0x029, {1, 2, 3, 4});
  const std::pair<const char*, double> cases[] = {{test_data::kTimestampInt, 5.0},
                                                  {test_data::kTimestampNegativeInt16, -300.0},
                                                  {test_data::kTimestampFloat32, 1.5},
                                                  {test_data::kIdAsInt16, 0.0}};
  for (const auto& [hex, expected_timestamp] : cases) {
    const Bytes bytes = from_hex(hex);
    CanFrame frame;
    double timestamp = -1.0;
    ASSERT_EQ(decode_datagram(at_buffer_end(bytes.data(), bytes.size()), bytes.size(), frame, timestamp),
              WireStatus::kOk);
    expect_same(frame, base);
    EXPECT_EQ(timestamp, expected_timestamp);
  }
}

TEST(UdpWire, RefusesWhatIsNotAValidClassicFrame) {
  EXPECT_EQ(decode_bytes(from_hex(test_data::kCanFd)), WireStatus::kNotClassicCan);
  EXPECT_EQ(decode_bytes(from_hex(test_data::kDlcNine)), WireStatus::kInvalidFrame);
  EXPECT_EQ(decode_bytes(from_hex(test_data::kDlcDataMismatch)), WireStatus::kInvalidFrame);
  EXPECT_EQ(decode_bytes(from_hex(test_data::kRemoteWithData)), WireStatus::kInvalidFrame);
  EXPECT_EQ(decode_bytes(from_hex(test_data::kStandardIdTooLarge)), WireStatus::kInvalidFrame);
  EXPECT_EQ(decode_bytes(from_hex(test_data::kMissingDlc)), WireStatus::kMissingField);
}

TEST(UdpWire, RefusesWrongValueTypes) {
  EXPECT_EQ(decode_bytes(from_hex(test_data::kIdAsString)), WireStatus::kMalformed);
  EXPECT_EQ(decode_bytes(from_hex(test_data::kBoolAsInt)), WireStatus::kMalformed);
  EXPECT_EQ(decode_bytes(from_hex(test_data::kDataAsList)), WireStatus::kMalformed);
  EXPECT_EQ(decode_bytes(from_hex(test_data::kNegativeId)), WireStatus::kMalformed);
}

// ---- round trips

TEST(UdpWire, RoundTripsEveryKindOfFrame) {
  std::vector<CanFrame> frames;
  for (uint8_t dlc = 0; dlc <= 8; ++dlc) {
    CanFrame f;
    f.id = 0x100u + dlc;
    f.dlc = dlc;
    for (uint8_t i = 0; i < dlc; ++i) f.data[i] = static_cast<uint8_t>(0xF0 + i);
    frames.push_back(f);
    f.is_remote = true;
    f.data = {};
    frames.push_back(f);
  }
  frames.push_back(make_frame(0x0, {}));
  frames.push_back(make_frame(kCanEffMask, {0xFF}, true));
  frames.push_back(make_frame(0x7F, {1}));    // positive fixint id
  frames.push_back(make_frame(0xFF, {1}));    // uint8 id
  frames.push_back(make_frame(0xFFFF, {1}, true));  // uint16 id
  for (const CanFrame& in : frames) {
    std::array<uint8_t, kMaxEncodedBytes> buffer{};
    const size_t size = encode_datagram(in, 42.125, buffer.data(), buffer.size());
    ASSERT_GT(size, 0u);
    CanFrame out;
    double timestamp = 0.0;
    ASSERT_EQ(decode_datagram(buffer.data(), size, out, timestamp), WireStatus::kOk) << in.id;
    expect_same(out, in);
    EXPECT_EQ(timestamp, 42.125);
  }
}

TEST(UdpWire, EncodeRefusesInvalidFrames) {
  std::array<uint8_t, kMaxEncodedBytes> buffer{};
  CanFrame too_long = make_frame(0x1, {});
  too_long.dlc = 9;
  CanFrame big_std_id = make_frame(0x800, {});
  CanFrame big_ext_id = make_frame(kCanEffMask + 1, {}, true);
  CanFrame remote_error = make_frame(0x1, {});
  remote_error.is_remote = remote_error.is_error = true;
  for (const CanFrame& f : {too_long, big_std_id, big_ext_id, remote_error}) {
    EXPECT_EQ(encode_datagram(f, 0.0, buffer.data(), buffer.size()), 0u) << f.id;
  }
}

TEST(UdpWire, EncodeNeverWritesPastCapacity) {
  const CanFrame largest = make_frame(kCanEffMask, {1, 2, 3, 4, 5, 6, 7, 8}, true);
  std::array<uint8_t, kMaxEncodedBytes + 16> buffer{};
  const size_t needed = encode_datagram(largest, 1.0, buffer.data(), kMaxEncodedBytes);
  ASSERT_GT(needed, 0u);
  EXPECT_LE(needed, kMaxEncodedBytes);
  for (size_t capacity = 0; capacity < needed; ++capacity) {
    buffer.fill(0xEE);
    EXPECT_EQ(encode_datagram(largest, 1.0, buffer.data(), capacity), 0u);
    for (size_t i = capacity; i < buffer.size(); ++i) ASSERT_EQ(buffer[i], 0xEE) << capacity;
  }
}

// ---- hostile input

TEST(UdpWire, EveryTruncationIsAnError) {
  for (const Golden& g : goldens()) {
    const Bytes whole = from_hex(g.hex);
    for (size_t size = 0; size < whole.size(); ++size) {
      const Bytes prefix(whole.begin(), whole.begin() + static_cast<long>(size));
      EXPECT_NE(decode_bytes(prefix), WireStatus::kOk) << g.name << " cut at " << size;
    }
  }
}

TEST(UdpWire, TrailingBytesAreAnError) {
  Bytes bytes = from_hex(test_data::kEncoderEstimates);
  bytes.push_back(0xC0);
  EXPECT_EQ(decode_bytes(bytes), WireStatus::kMalformed);
}

TEST(UdpWire, HugeDeclaredLengthsAreTruncationNotReads) {
  // map32 claiming 4e9 entries; bin32 / str32 / array32 claiming 4 GiB.
  EXPECT_EQ(decode_bytes({0xDF, 0xFF, 0xFF, 0xFF, 0xFF, 0xA1, 'x', 0xC0}), WireStatus::kTruncated);
  EXPECT_EQ(decode_bytes({0x81, 0xA4, 'd', 'a', 't', 'a', 0xC6, 0xFF, 0xFF, 0xFF, 0xFF, 1}),
            WireStatus::kTruncated);
  EXPECT_EQ(decode_bytes({0x81, 0xDB, 0xFF, 0xFF, 0xFF, 0xFF, 'x'}), WireStatus::kTruncated);
  EXPECT_EQ(decode_bytes({0x81, 0xA1, 'x', 0xDD, 0xFF, 0xFF, 0xFF, 0xFF, 0xC0}), WireStatus::kTruncated);
  EXPECT_EQ(decode_bytes({0x81, 0xA1, 'x', 0xC9, 0xFF, 0xFF, 0xFF, 0xFF, 0x01}), WireStatus::kTruncated);
}

TEST(UdpWire, DeepNestingIsSkippedWithoutRecursion) {
  // {"x": [[[[...nil...]]]]} 100000 levels deep, then the frame's keys.
  const Bytes frame = from_hex(test_data::kEncoderEstimates);
  Bytes bytes = {static_cast<uint8_t>(frame[0] + 1), 0xA1, 'x'};  // fixmap with one more entry
  bytes.insert(bytes.end(), 100000, 0x91);
  bytes.push_back(0xC0);
  bytes.insert(bytes.end(), frame.begin() + 1, frame.end());
  EXPECT_EQ(decode_bytes(bytes), WireStatus::kOk);
}

TEST(UdpWire, NotAMapOrNotStringKeys) {
  EXPECT_EQ(decode_bytes({}), WireStatus::kTruncated);
  EXPECT_EQ(decode_bytes({0x93, 1, 2, 3}), WireStatus::kMalformed);  // an array
  EXPECT_EQ(decode_bytes({0xC1}), WireStatus::kMalformed);            // the never-used tag
  EXPECT_EQ(decode_bytes({0x81, 0x01, 0x02}), WireStatus::kMalformed);  // int key
  EXPECT_EQ(decode_bytes({0x81, 0xA1, 'x', 0xC1}), WireStatus::kMalformed);
}

TEST(UdpWire, FuzzedInputNeverCrashesOrAllocates) {
  // Fixed seed: failures reproduce. Mutations of real datagrams reach deep
  // into the decoder; pure noise covers the tag dispatch.
  std::mt19937 rng(20240613u);
  std::vector<Bytes> seeds;
  for (const Golden& g : goldens()) seeds.push_back(from_hex(g.hex));
  for (const char* hex : {test_data::kExtraKeys, test_data::kTimestampNegativeInt16, test_data::kTimestampFloat32}) {
    seeds.push_back(from_hex(hex));
  }
  std::array<uint8_t, 512> input{};
  uint64_t accepted = 0;
  uint64_t rejected = 0;

  armloop::testing::MallocGuard guard;
  for (int iteration = 0; iteration < 200000; ++iteration) {
    size_t size = 0;
    if (iteration % 4 == 0) {
      size = rng() % input.size();
      for (size_t i = 0; i < size; ++i) input[i] = static_cast<uint8_t>(rng());
    } else {
      const Bytes& seed = seeds[rng() % seeds.size()];
      size = seed.size();
      std::memcpy(input.data(), seed.data(), size);
      const int mutations = 1 + static_cast<int>(rng() % 4);
      for (int m = 0; m < mutations; ++m) {
        const size_t at = rng() % size;
        switch (rng() % 3) {
          case 0: input[at] ^= static_cast<uint8_t>(1u << (rng() % 8)); break;
          case 1: input[at] = static_cast<uint8_t>(rng()); break;
          default: size = at; break;  // truncate
        }
        if (size == 0) break;
      }
    }
    CanFrame frame;
    double timestamp = 0.0;
    if (decode_datagram(at_buffer_end(input.data(), size), size, frame, timestamp) == WireStatus::kOk) {
      ++accepted;
      // Whatever got through is a frame every backend accepts.
      std::array<uint8_t, kMaxEncodedBytes> out{};
      ASSERT_GT(encode_datagram(frame, timestamp, out.data(), out.size()), 0u) << iteration;
    } else {
      ++rejected;
    }
  }
  EXPECT_EQ(guard.allocations(), 0u);
  EXPECT_GT(accepted, 0u);  // mutations that keep a valid frame (e.g. in data bytes)
  EXPECT_GT(rejected, 0u);
}

TEST(UdpWire, EncodeAndDecodeDoNotAllocate) {
  const Bytes golden = from_hex(test_data::kExtraKeys);
  std::array<uint8_t, kMaxEncodedBytes> buffer{};
  armloop::testing::MallocGuard guard;
  for (uint32_t i = 0; i < 1000; ++i) {
    CanFrame frame;
    double timestamp = 0.0;
    ASSERT_EQ(decode_datagram(golden.data(), golden.size(), frame, timestamp), WireStatus::kOk);
    frame.id = i & kCanSffMask;
    ASSERT_GT(encode_datagram(frame, timestamp, buffer.data(), buffer.size()), 0u);
  }
  EXPECT_EQ(guard.allocations(), 0u);
}

}  // namespace
}  // namespace armloop::io::udp_wire
