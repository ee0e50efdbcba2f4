#include "armloop/learned/aligned_buffer.hpp"

#include <cstring>
#include <new>
#include <utility>

#include "armloop_nn/armloop_nn.h"

namespace armloop::learned {

static_assert(AlignedBuffer::kAlignment == ARMLOOP_NN_ALIGNMENT);

AlignedBuffer::AlignedBuffer(std::size_t bytes) {
  const std::size_t blocks = bytes == 0 ? 1 : (bytes + kAlignment - 1) / kAlignment;
  size_ = blocks * kAlignment;
  data_ = ::operator new(size_, std::align_val_t{kAlignment});
  std::memset(data_, 0, size_);
}

AlignedBuffer::~AlignedBuffer() {
  if (data_ != nullptr) ::operator delete(data_, std::align_val_t{kAlignment});
}

AlignedBuffer::AlignedBuffer(AlignedBuffer&& other) noexcept
    : data_(std::exchange(other.data_, nullptr)), size_(std::exchange(other.size_, 0)) {}

AlignedBuffer& AlignedBuffer::operator=(AlignedBuffer&& other) noexcept {
  if (this != &other) {
    if (data_ != nullptr) ::operator delete(data_, std::align_val_t{kAlignment});
    data_ = std::exchange(other.data_, nullptr);
    size_ = std::exchange(other.size_, 0);
  }
  return *this;
}

}  // namespace armloop::learned
