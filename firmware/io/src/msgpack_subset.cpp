#include "msgpack_subset.hpp"

#include <cstring>

namespace armloop::io::msgpack {
namespace {

// msgpack tags (https://github.com/msgpack/msgpack/blob/master/spec.md).
constexpr uint8_t kPositiveFixintMax = 0x7f;
constexpr uint8_t kFixmap = 0x80;
constexpr uint8_t kFixarray = 0x90;
constexpr uint8_t kFixstr = 0xa0;
constexpr uint8_t kNil = 0xc0;
constexpr uint8_t kNeverUsed = 0xc1;
constexpr uint8_t kFalse = 0xc2;
constexpr uint8_t kTrue = 0xc3;
constexpr uint8_t kBin8 = 0xc4;
constexpr uint8_t kBin16 = 0xc5;
constexpr uint8_t kBin32 = 0xc6;
constexpr uint8_t kExt8 = 0xc7;
constexpr uint8_t kExt32 = 0xc9;
constexpr uint8_t kFloat32 = 0xca;
constexpr uint8_t kFloat64 = 0xcb;
constexpr uint8_t kUint8 = 0xcc;
constexpr uint8_t kUint16 = 0xcd;
constexpr uint8_t kUint32 = 0xce;
constexpr uint8_t kUint64 = 0xcf;
constexpr uint8_t kInt8 = 0xd0;
constexpr uint8_t kInt64 = 0xd3;
constexpr uint8_t kFixext1 = 0xd4;
constexpr uint8_t kFixext16 = 0xd8;
constexpr uint8_t kStr8 = 0xd9;
constexpr uint8_t kStr16 = 0xda;
constexpr uint8_t kStr32 = 0xdb;
constexpr uint8_t kArray16 = 0xdc;
constexpr uint8_t kArray32 = 0xdd;
constexpr uint8_t kMap16 = 0xde;
constexpr uint8_t kMap32 = 0xdf;
constexpr uint8_t kNegativeFixintMin = 0xe0;

constexpr bool in(uint8_t tag, uint8_t first, uint8_t last) { return tag >= first && tag <= last; }

// uint8..uint64 and int8..int64 are 1 << (tag & 3) bytes wide.
constexpr size_t int_width(uint8_t tag) { return size_t{1} << (tag & 0x3u); }

// The payload of ext8..ext32 / fixext1..16 after their length, plus the type byte.
constexpr size_t fixext_width(uint8_t tag) { return size_t{1} << (tag - kFixext1); }

}  // namespace

// ---- Reader

bool Reader::take(size_t count, const uint8_t*& at) noexcept {
  if (count > remaining()) return false;
  at = cursor_;
  cursor_ += count;
  return true;
}

bool Reader::take_be(size_t width, uint64_t& value) noexcept {
  const uint8_t* at = nullptr;
  if (!take(width, at)) return false;
  value = 0;
  for (size_t i = 0; i < width; ++i) value = (value << 8) | at[i];
  return true;
}

bool Reader::take_tag(uint8_t& tag) noexcept {
  const uint8_t* at = nullptr;
  if (!take(1, at)) return false;
  tag = *at;
  return true;
}

ReadStatus Reader::map_header(uint32_t& entries) noexcept {
  uint8_t tag = 0;
  if (!take_tag(tag)) return ReadStatus::kTruncated;
  uint64_t count = 0;
  if (in(tag, kFixmap, kFixmap + 0x0f)) {
    count = tag & 0x0fu;
  } else if (tag == kMap16 || tag == kMap32) {
    if (!take_be(tag == kMap16 ? 2 : 4, count)) return ReadStatus::kTruncated;
  } else {
    return ReadStatus::kWrongType;
  }
  entries = static_cast<uint32_t>(count);
  return ReadStatus::kOk;
}

ReadStatus Reader::str(std::string_view& value) noexcept {
  uint8_t tag = 0;
  if (!take_tag(tag)) return ReadStatus::kTruncated;
  uint64_t length = 0;
  if (in(tag, kFixstr, kFixstr + 0x1f)) {
    length = tag & 0x1fu;
  } else if (in(tag, kStr8, kStr32)) {
    if (!take_be(size_t{1} << (tag - kStr8), length)) return ReadStatus::kTruncated;
  } else {
    return ReadStatus::kWrongType;
  }
  const uint8_t* at = nullptr;
  if (!take(length, at)) return ReadStatus::kTruncated;
  value = std::string_view(reinterpret_cast<const char*>(at), length);
  return ReadStatus::kOk;
}

ReadStatus Reader::boolean(bool& value) noexcept {
  uint8_t tag = 0;
  if (!take_tag(tag)) return ReadStatus::kTruncated;
  if (tag != kTrue && tag != kFalse) return ReadStatus::kWrongType;
  value = tag == kTrue;
  return ReadStatus::kOk;
}

ReadStatus Reader::unsigned_int(uint64_t& value) noexcept {
  uint8_t tag = 0;
  if (!take_tag(tag)) return ReadStatus::kTruncated;
  if (tag <= kPositiveFixintMax) {
    value = tag;
    return ReadStatus::kOk;
  }
  if (!in(tag, kUint8, kInt64)) return ReadStatus::kWrongType;  // incl. negative fixint
  const size_t width = int_width(tag);
  uint64_t bits = 0;
  if (!take_be(width, bits)) return ReadStatus::kTruncated;
  const bool is_signed = tag >= kInt8;
  if (is_signed && ((bits >> (8 * width - 1)) & 1u) != 0) return ReadStatus::kWrongType;
  value = bits;
  return ReadStatus::kOk;
}

ReadStatus Reader::number(double& value) noexcept {
  uint8_t tag = 0;
  if (!take_tag(tag)) return ReadStatus::kTruncated;
  if (tag <= kPositiveFixintMax) {
    value = tag;
    return ReadStatus::kOk;
  }
  if (tag >= kNegativeFixintMin) {
    value = static_cast<int8_t>(tag);
    return ReadStatus::kOk;
  }
  if (tag == kFloat32 || tag == kFloat64) {
    uint64_t bits = 0;
    if (!take_be(tag == kFloat32 ? 4 : 8, bits)) return ReadStatus::kTruncated;
    if (tag == kFloat32) {
      const auto bits32 = static_cast<uint32_t>(bits);
      float f = 0.0f;
      std::memcpy(&f, &bits32, sizeof f);
      value = f;
    } else {
      std::memcpy(&value, &bits, sizeof value);
    }
    return ReadStatus::kOk;
  }
  if (!in(tag, kUint8, kInt64)) return ReadStatus::kWrongType;
  const size_t width = int_width(tag);
  uint64_t bits = 0;
  if (!take_be(width, bits)) return ReadStatus::kTruncated;
  const bool negative = tag >= kInt8 && ((bits >> (8 * width - 1)) & 1u) != 0;
  if (!negative) {
    value = static_cast<double>(bits);
  } else {
    // Two's complement magnitude within `width` bytes, without signed overflow.
    const uint64_t mask = width == 8 ? ~uint64_t{0} : (uint64_t{1} << (8 * width)) - 1;
    value = -static_cast<double>((~bits + 1) & mask);
  }
  return ReadStatus::kOk;
}

ReadStatus Reader::bin(const uint8_t*& bytes, uint32_t& length) noexcept {
  uint8_t tag = 0;
  if (!take_tag(tag)) return ReadStatus::kTruncated;
  if (!in(tag, kBin8, kBin32)) return ReadStatus::kWrongType;
  uint64_t count = 0;
  if (!take_be(size_t{1} << (tag - kBin8), count)) return ReadStatus::kTruncated;
  if (!take(count, bytes)) return ReadStatus::kTruncated;
  length = static_cast<uint32_t>(count);
  return ReadStatus::kOk;
}

ReadStatus Reader::skip() noexcept {
  // One counter of values still to skip instead of recursion: a container
  // adds its children to it. Every value takes at least one byte, so more
  // pending values than bytes left means truncation. That bounds the loop
  // by the datagram size whatever the nesting or the declared lengths.
  uint64_t pending = 1;
  while (pending > 0) {
    if (pending > remaining()) return ReadStatus::kTruncated;
    --pending;
    uint8_t tag = 0;
    static_cast<void>(take_tag(tag));  // cannot fail: remaining() >= pending + 1
    uint64_t payload = 0;              // bytes after the tag and length fields
    uint64_t count = 0;
    if (tag <= kPositiveFixintMax || tag >= kNegativeFixintMin || tag == kNil || tag == kTrue ||
        tag == kFalse) {
      // the tag is the whole value
    } else if (in(tag, kFixmap, kFixmap + 0x0f)) {
      pending += 2 * uint64_t{tag & 0x0fu};
    } else if (in(tag, kFixarray, kFixarray + 0x0f)) {
      pending += tag & 0x0fu;
    } else if (in(tag, kFixstr, kFixstr + 0x1f)) {
      payload = tag & 0x1fu;
    } else if (tag == kNeverUsed) {
      return ReadStatus::kWrongType;
    } else if (in(tag, kBin8, kBin32)) {
      if (!take_be(size_t{1} << (tag - kBin8), payload)) return ReadStatus::kTruncated;
    } else if (in(tag, kExt8, kExt32)) {
      if (!take_be(size_t{1} << (tag - kExt8), payload)) return ReadStatus::kTruncated;
      payload += 1;  // the extension type byte
    } else if (tag == kFloat32 || tag == kFloat64) {
      payload = tag == kFloat32 ? 4 : 8;
    } else if (in(tag, kUint8, kInt64)) {
      payload = int_width(tag);
    } else if (in(tag, kFixext1, kFixext16)) {
      payload = 1 + fixext_width(tag);
    } else if (in(tag, kStr8, kStr32)) {
      if (!take_be(size_t{1} << (tag - kStr8), payload)) return ReadStatus::kTruncated;
    } else if (tag == kArray16 || tag == kArray32) {
      if (!take_be(tag == kArray16 ? 2 : 4, count)) return ReadStatus::kTruncated;
      pending += count;
    } else {  // kMap16, kMap32: every other tag is handled above
      if (!take_be(tag == kMap16 ? 2 : 4, count)) return ReadStatus::kTruncated;
      pending += 2 * count;
    }
    const uint8_t* ignored = nullptr;
    if (!take(payload, ignored)) return ReadStatus::kTruncated;
  }
  return ReadStatus::kOk;
}

// ---- Writer

void Writer::put(const uint8_t* bytes, size_t count) noexcept {
  if (overflow_ || count > capacity_ - size_) {
    overflow_ = true;
    return;
  }
  std::memcpy(out_ + size_, bytes, count);
  size_ += count;
}

void Writer::put_tag_be(uint8_t tag, uint64_t value, size_t width) noexcept {
  uint8_t bytes[1 + sizeof(uint64_t)] = {tag};
  for (size_t i = 0; i < width; ++i) {
    bytes[1 + i] = static_cast<uint8_t>(value >> (8 * (width - 1 - i)));
  }
  put(bytes, 1 + width);
}

void Writer::map_header(uint32_t entries) noexcept {
  if (entries <= 0x0f) {
    put_tag_be(static_cast<uint8_t>(kFixmap | entries), 0, 0);
  } else if (entries <= 0xffff) {
    put_tag_be(kMap16, entries, 2);
  } else {
    put_tag_be(kMap32, entries, 4);
  }
}

void Writer::str(std::string_view value) noexcept {
  const size_t length = value.size();
  if (length <= 0x1f) {
    put_tag_be(static_cast<uint8_t>(kFixstr | length), 0, 0);
  } else if (length <= 0xff) {
    put_tag_be(kStr8, length, 1);
  } else if (length <= 0xffff) {
    put_tag_be(kStr16, length, 2);
  } else {
    put_tag_be(kStr32, length, 4);
  }
  put(reinterpret_cast<const uint8_t*>(value.data()), length);
}

void Writer::nil() noexcept { put_tag_be(kNil, 0, 0); }

void Writer::boolean(bool value) noexcept { put_tag_be(value ? kTrue : kFalse, 0, 0); }

void Writer::unsigned_int(uint64_t value) noexcept {
  if (value <= kPositiveFixintMax) {
    put_tag_be(static_cast<uint8_t>(value), 0, 0);
  } else if (value <= 0xff) {
    put_tag_be(kUint8, value, 1);
  } else if (value <= 0xffff) {
    put_tag_be(kUint16, value, 2);
  } else if (value <= 0xffffffff) {
    put_tag_be(kUint32, value, 4);
  } else {
    put_tag_be(kUint64, value, 8);
  }
}

void Writer::float64(double value) noexcept {
  uint64_t bits = 0;
  std::memcpy(&bits, &value, sizeof bits);
  put_tag_be(kFloat64, bits, 8);
}

void Writer::bin(const uint8_t* bytes, size_t length) noexcept {
  if (length <= 0xff) {
    put_tag_be(kBin8, length, 1);
  } else if (length <= 0xffff) {
    put_tag_be(kBin16, length, 2);
  } else {
    put_tag_be(kBin32, length, 4);
  }
  put(bytes, length);
}

}  // namespace armloop::io::msgpack
