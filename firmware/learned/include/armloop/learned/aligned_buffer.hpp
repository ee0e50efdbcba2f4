// A heap buffer with the NN runtime's alignment (ARMLOOP_NN_ALIGNMENT = 64
// bytes), allocated once at set-up for a net's state or scratch. Move-only.
#pragma once

#include <cstddef>

namespace armloop::learned {

class AlignedBuffer {
 public:
  static constexpr std::size_t kAlignment = 64;

  AlignedBuffer() = default;
  // Set-up: `bytes` rounded up to a multiple of kAlignment (at least one
  // block, so data() is never null), zero-filled. Throws std::bad_alloc.
  explicit AlignedBuffer(std::size_t bytes);
  ~AlignedBuffer();
  AlignedBuffer(AlignedBuffer&& other) noexcept;
  AlignedBuffer& operator=(AlignedBuffer&& other) noexcept;
  AlignedBuffer(const AlignedBuffer&) = delete;
  AlignedBuffer& operator=(const AlignedBuffer&) = delete;

  void* data() noexcept { return data_; }
  const void* data() const noexcept { return data_; }
  std::size_t size() const noexcept { return size_; }

 private:
  void* data_ = nullptr;
  std::size_t size_ = 0;
};

}  // namespace armloop::learned
