/* The portable C path of the hot primitives (the reference): plain loops.
 * Integer sums are exact in any order; the float matrix-vector product keeps
 * eight independent partial sums (four rows, even and odd k) so it is not
 * one long chain of dependent adds. */
#include <math.h>

#include "nn_fixed.h"
#include "nn_kernels.h"

static void mv_f32_portable(const float* w, int32_t rows, int32_t cols, const float* x, const float* add,
                            float* y) {
  const size_t n = (size_t)cols;
  const size_t n2 = n & ~(size_t)1;
  int32_t r = 0;
  /* four rows per pass over x, two partial sums per row (even and odd k):
   * eight independent chains of adds */
  for (; r + 4 <= rows; r += 4) {
    const float* w0 = w + (size_t)r * n;
    const float* w1 = w0 + n;
    const float* w2 = w1 + n;
    const float* w3 = w2 + n;
    float a0 = 0.0f, a1 = 0.0f, a2 = 0.0f, a3 = 0.0f;
    float b0 = 0.0f, b1 = 0.0f, b2 = 0.0f, b3 = 0.0f;
    size_t k;
    for (k = 0; k < n2; k += 2) {
      const float xa = x[k], xb = x[k + 1];
      a0 += w0[k] * xa;
      b0 += w0[k + 1] * xb;
      a1 += w1[k] * xa;
      b1 += w1[k + 1] * xb;
      a2 += w2[k] * xa;
      b2 += w2[k + 1] * xb;
      a3 += w3[k] * xa;
      b3 += w3[k + 1] * xb;
    }
    if (k < n) {
      const float xa = x[k];
      a0 += w0[k] * xa;
      a1 += w1[k] * xa;
      a2 += w2[k] * xa;
      a3 += w3[k] * xa;
    }
    a0 += b0;
    a1 += b1;
    a2 += b2;
    a3 += b3;
    if (add != NULL) {
      a0 = add[r] + a0;
      a1 = add[r + 1] + a1;
      a2 = add[r + 2] + a2;
      a3 = add[r + 3] + a3;
    }
    y[r] = a0;
    y[r + 1] = a1;
    y[r + 2] = a2;
    y[r + 3] = a3;
  }
  for (; r < rows; ++r) {
    const float* wr = w + (size_t)r * n;
    float s = 0.0f;
    size_t k;
    for (k = 0; k < n; ++k) s += wr[k] * x[k];
    y[r] = add != NULL ? add[r] + s : s;
  }
}

static void mv_s8_portable(const int8_t* w, int32_t rows, int32_t cols, const int8_t* x, const int32_t* add,
                           int32_t* y) {
  const size_t n = (size_t)cols;
  int32_t r;
  for (r = 0; r < rows; ++r) {
    const int8_t* wr = w + (size_t)r * n;
    int32_t s = 0;
    size_t k;
    for (k = 0; k < n; ++k) s += (int32_t)wr[k] * (int32_t)x[k];
    y[r] = add != NULL ? add[r] + s : s;
  }
}

static void sigmoid_f32_portable(const float* in, float* out, int32_t n) {
  int32_t i;
  for (i = 0; i < n; ++i) out[i] = 1.0f / (1.0f + expf(-in[i]));
}

static void tanh_f32_portable(const float* in, float* out, int32_t n) {
  int32_t i;
  for (i = 0; i < n; ++i) out[i] = tanhf(in[i]);
}

static void sigmoid_q15_portable(const int16_t* in, int16_t* out, int32_t n) {
  int32_t i;
  for (i = 0; i < n; ++i) out[i] = armloop_nn_sigmoid_q15(in[i]);
}

static void tanh_q15_portable(const int16_t* in, int16_t* out, int32_t n) {
  int32_t i;
  for (i = 0; i < n; ++i) out[i] = armloop_nn_tanh_q15(in[i]);
}

void armloop_nn_requant2_sat16_portable(const int32_t* a, const int32_t* am, const int32_t* as, const int32_t* b,
                                    const int32_t* bm, const int32_t* bs, int16_t* out, int32_t n) {
  int32_t i;
  for (i = 0; i < n; ++i)
    out[i] = armloop_nn_sat16(armloop_nn_requantize(a[i], am[i], as[i]) + armloop_nn_requantize(b[i], bm[i], bs[i]));
}

void armloop_nn_gru_n_sat16_portable(const int32_t* a, const int32_t* am, const int32_t* as, const int32_t* b,
                                     const int32_t* bm, const int32_t* bs, const int16_t* r, int16_t* out, int32_t n) {
  int32_t i;
  for (i = 0; i < n; ++i) {
    const int64_t gx = armloop_nn_requantize(a[i], am[i], as[i]);
    const int16_t gh = armloop_nn_sat16(armloop_nn_requantize(b[i], bm[i], bs[i]));
    out[i] = armloop_nn_sat16(gx + armloop_nn_rshift_round32((int32_t)r[i] * (int32_t)gh, 15));
  }
}

const armloop_nn_kernels armloop_nn_kernels_portable = {
    "portable",          mv_f32_portable,      mv_s8_portable,   sigmoid_f32_portable,   tanh_f32_portable,
    sigmoid_q15_portable, tanh_q15_portable, armloop_nn_requant2_sat16_portable, armloop_nn_gru_n_sat16_portable,
};
