// Shared helpers of the armloop::nn suites: deterministic random data,
// 64-byte aligned buffers, the exporter's multiplier rule, and references
// written straight from docs/nn_runtime.md in int64 / double (independent
// of the runtime's sources, which they check).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <memory>
#include <new>
#include <random>
#include <stdexcept>
#include <utility>
#include <vector>

#include "armloop_nn/armloop_nn.h"
#include "nn_activation.h"
#include "nn_kernels.h"

namespace nntest {

// ---- data ------------------------------------------------------------------

class Rng {
 public:
  explicit Rng(uint64_t seed) : gen_(seed) {}
  int32_t uniform_int(int32_t lo, int32_t hi) { return std::uniform_int_distribution<int32_t>(lo, hi)(gen_); }
  double uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(gen_); }
  float uniform_f(float lo, float hi) { return static_cast<float>(uniform(lo, hi)); }
  std::vector<int8_t> s8(size_t n, int lo = -127, int hi = 127) {
    std::vector<int8_t> v(n);
    for (auto& e : v) e = static_cast<int8_t>(uniform_int(lo, hi));
    return v;
  }
  std::vector<float> f32(size_t n, float a) {
    std::vector<float> v(n);
    for (auto& e : v) e = uniform_f(-a, a);
    return v;
  }
  std::vector<int32_t> s32(size_t n, int32_t lo, int32_t hi) {
    std::vector<int32_t> v(n);
    for (auto& e : v) e = uniform_int(lo, hi);
    return v;
  }

 private:
  std::mt19937_64 gen_;
};

// A 64-byte aligned, zeroed byte buffer (state / scratch of the runtime).
class AlignedBuffer {
 public:
  explicit AlignedBuffer(size_t bytes) : size_(bytes == 0 ? 64 : bytes) {
    data_ = static_cast<unsigned char*>(::operator new(size_, std::align_val_t(ARMLOOP_NN_ALIGNMENT)));
    std::memset(data_, 0, size_);
  }
  ~AlignedBuffer() { ::operator delete(data_, std::align_val_t(ARMLOOP_NN_ALIGNMENT)); }
  AlignedBuffer(const AlignedBuffer&) = delete;
  AlignedBuffer& operator=(const AlignedBuffer&) = delete;
  void* get() { return data_; }
  unsigned char* bytes() { return data_; }
  size_t size() const { return size_; }
  void fill(unsigned char v) { std::memset(data_, v, size_); }

 private:
  size_t size_;
  unsigned char* data_;
};

// Every kernel table compiled into this build (portable first).
inline std::vector<const armloop_nn_kernels*> variants() {
  std::vector<const armloop_nn_kernels*> v;
  for (const armloop_nn_kernels* const* k = armloop_nn_kernel_variants; *k != nullptr; ++k) v.push_back(*k);
  return v;
}

// ---- the exporter's (mult, shift) of a real multiplier m >= 0 ----------------

inline std::pair<int32_t, int32_t> quantize_multiplier(double m) {
  if (m == 0.0) return {0, 0};
  int e = 0;
  const double f = std::frexp(m, &e);
  int64_t mult = static_cast<int64_t>(std::nearbyint(std::ldexp(f, 31)));  // half even
  if (mult == (int64_t{1} << 31)) {
    mult = int64_t{1} << 30;
    e += 1;
  }
  if (31 - e > 62) return {0, 0};
  if (31 - e < 1) throw std::invalid_argument("multiplier >= 2^30");
  return {static_cast<int32_t>(mult), static_cast<int32_t>(e)};
}

// ---- integer reference (docs/nn_runtime.md), int64 throughout ---------------

inline int64_t ref_rshift_round(int64_t v, int r) { return (v + (int64_t{1} << (r - 1))) >> r; }
inline int64_t ref_requantize(int64_t acc, int64_t mult, int64_t shift) {
  return ref_rshift_round(acc * mult, static_cast<int>(31 - shift));
}
inline int64_t ref_sat(int64_t v, int64_t lo, int64_t hi) { return std::min(std::max(v, lo), hi); }
inline int64_t ref_sat8(int64_t v) { return ref_sat(v, -128, 127); }
inline int64_t ref_sat16(int64_t v) { return ref_sat(v, -32768, 32767); }

inline int64_t ref_interp(const int16_t* t, int64_t v) {
  const int64_t u = v + 32768;
  const int64_t i = u >> 7;
  const int64_t f = u & 127;
  return t[i] + ref_rshift_round((t[i + 1] - t[i]) * f, 7);
}
inline int64_t ref_sigmoid_q15(int64_t v) { return ref_interp(armloop_nn_sigmoid_table, v); }
inline int64_t ref_tanh_q15(int64_t v) { return ref_interp(armloop_nn_tanh_table, v); }

// acc[c] = b[c] + sum_k W[c,k] x[k], exact in int64.
inline std::vector<int64_t> ref_matvec(const int8_t* w, const int32_t* b, int rows, int cols, const int8_t* x) {
  std::vector<int64_t> acc(static_cast<size_t>(rows));
  for (int r = 0; r < rows; ++r) {
    int64_t s = b != nullptr ? b[r] : 0;
    for (int k = 0; k < cols; ++k) s += int64_t{w[static_cast<size_t>(r) * static_cast<size_t>(cols) + static_cast<size_t>(k)]} * x[k];
    acc[static_cast<size_t>(r)] = s;
  }
  return acc;
}

inline std::vector<double> ref_matvec_f(const float* w, const float* b, int rows, int cols, const float* x) {
  std::vector<double> acc(static_cast<size_t>(rows));
  for (int r = 0; r < rows; ++r) {
    double s = b != nullptr ? double{b[r]} : 0.0;
    for (int k = 0; k < cols; ++k)
      s += double{w[static_cast<size_t>(r) * static_cast<size_t>(cols) + static_cast<size_t>(k)]} * double{x[k]};
    acc[static_cast<size_t>(r)] = s;
  }
  return acc;
}

// ---- random quantised layers, the exporter's way -------------------------------

// Row scales s_w, int8 rows, bias at s_w * s_in, multipliers to a target scale.
struct QuantRows {
  std::vector<int8_t> w;
  std::vector<double> s_w;
  std::vector<int32_t> bias;
  std::vector<int32_t> mult, shift;
};

// out_scale_of(row s_w) is the real multiplier's denominator: m = s_in * s_w / s_out.
inline QuantRows make_quant_rows(Rng& rng, int rows, int cols, double s_in, double s_out, double w_abs,
                                 double b_abs, bool with_bias) {
  QuantRows q;
  q.w = rng.s8(static_cast<size_t>(rows) * static_cast<size_t>(cols));
  for (int r = 0; r < rows; ++r) {
    const double sw = w_abs * rng.uniform(0.3, 1.0) / 127.0;
    q.s_w.push_back(sw);
    if (with_bias) q.bias.push_back(static_cast<int32_t>(std::nearbyint(rng.uniform(-b_abs, b_abs) / (sw * s_in))));
    const auto mq = quantize_multiplier(s_in * sw / s_out);
    q.mult.push_back(mq.first);
    q.shift.push_back(mq.second);
  }
  return q;
}

}  // namespace nntest
