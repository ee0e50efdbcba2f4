// A bounded msgpack reader and writer for the few types python-can's
// udp_multicast datagrams use (map, str, bin, nil, bool, int, float).
// msgpack-c's unpacker is not used because it allocates (zones).
//
// Real-time: every member is noexcept, allocation-free and bounded by the
// buffer size. The reader never reads past `size`; the writer never writes
// past `capacity` (it latches an overflow instead).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>

namespace armloop::io::msgpack {

enum class ReadStatus : uint8_t {
  kOk = 0,
  kTruncated,  // the buffer ends inside the value
  kWrongType,  // a value of another type (or the never-used tag 0xc1)
};

class Reader {
 public:
  Reader(const uint8_t* data, size_t size) noexcept : cursor_(data), end_(data + size) {}

  ReadStatus map_header(uint32_t& entries) noexcept;
  // The chars point into the buffer; they are not NUL-terminated.
  ReadStatus str(std::string_view& value) noexcept;
  ReadStatus boolean(bool& value) noexcept;
  // Any integer encoding holding a value >= 0 (negative ones: kWrongType).
  ReadStatus unsigned_int(uint64_t& value) noexcept;
  // float32, float64 or any integer.
  ReadStatus number(double& value) noexcept;
  // The bytes point into the buffer.
  ReadStatus bin(const uint8_t*& bytes, uint32_t& length) noexcept;
  // Skips one value of any type, containers and extension types included.
  ReadStatus skip() noexcept;

  size_t remaining() const noexcept { return static_cast<size_t>(end_ - cursor_); }

 private:
  bool take(size_t count, const uint8_t*& at) noexcept;
  bool take_be(size_t width, uint64_t& value) noexcept;
  bool take_tag(uint8_t& tag) noexcept;

  const uint8_t* cursor_;
  const uint8_t* end_;
};

class Writer {
 public:
  Writer(uint8_t* out, size_t capacity) noexcept : out_(out), capacity_(capacity) {}

  void map_header(uint32_t entries) noexcept;
  void str(std::string_view value) noexcept;
  void nil() noexcept;
  void boolean(bool value) noexcept;
  // The shortest encoding, as msgpack-python and msgpack-c choose it.
  void unsigned_int(uint64_t value) noexcept;
  void float64(double value) noexcept;
  void bin(const uint8_t* bytes, size_t length) noexcept;

  bool ok() const noexcept { return !overflow_; }
  size_t size() const noexcept { return size_; }

 private:
  void put(const uint8_t* bytes, size_t count) noexcept;
  void put_tag_be(uint8_t tag, uint64_t value, size_t width) noexcept;

  uint8_t* out_;
  size_t capacity_;
  size_t size_ = 0;
  bool overflow_ = false;
};

}  // namespace armloop::io::msgpack
