/* Set-up-time parameter checks shared by the model validators (rnn_model.c,
 * ik_seed.c): one definition of "finite", "a legal dimension", "a legal
 * requantisation" and "an int8 layer whose int32 accumulator cannot
 * overflow", so the two validators cannot drift apart.
 *
 * Internal to firmware/nn; valid C99. */
#ifndef ARMLOOP_NN_VALIDATE_H
#define ARMLOOP_NN_VALIDATE_H

#include <math.h>
#include <stddef.h>
#include <stdint.h>

#include "armloop_nn/armloop_nn.h"

static inline int nn_dim_ok(int32_t n) { return n >= 1 && n <= ARMLOOP_NN_MAX_FEATURES; }

/* NULL counts as not finite: a missing parameter array is a bad model. */
static inline int nn_finite_d(const double* v, int32_t n) {
  int32_t i;
  if (v == NULL) return 0;
  for (i = 0; i < n; ++i)
    if (!isfinite(v[i])) return 0;
  return 1;
}

/* The input and output normalisation of a net or stage all finite. */
static inline int nn_norm_ok(int32_t n_inputs, int32_t n_outputs, const double* in_mean, const double* in_inv_std,
                             const double* out_mean, const double* out_std) {
  return nn_finite_d(in_mean, n_inputs) && nn_finite_d(in_inv_std, n_inputs) && nn_finite_d(out_mean, n_outputs) &&
         nn_finite_d(out_std, n_outputs);
}

/* float parameters finite (the vector exp/tanh clamp their argument, so a
 * NaN weight would not even propagate the same way on every path) */
static inline int nn_finite_f(const float* v, size_t n) {
  size_t i;
  if (v == NULL) return 0;
  for (i = 0; i < n; ++i)
    if (!isfinite(v[i])) return 0;
  return 1;
}

/* mult in [2^30, 2^31) or 0; 1 <= 31 - shift <= 62 (docs/nn_runtime.md). */
static inline int nn_requant_ok(const int32_t* mult, const int32_t* shift, int32_t n) {
  int32_t i;
  if (mult == NULL || shift == NULL) return 0;
  for (i = 0; i < n; ++i) {
    if (mult[i] != 0 && mult[i] < (INT32_C(1) << 30)) return 0;
    if (shift[i] < 31 - 62 || shift[i] > 31 - 1) return 0;
  }
  return 1;
}

/* int8 weights in [-127, 127] and |bias| <= 2^31 - 1 - in * 127 * max_abs_in:
 * the int32 accumulator b + sum_k w x (|x| <= max_abs_in) can never
 * overflow. bias may be NULL (a product with no bias of its own). */
static inline int nn_s8_rows_ok(const int8_t* w, const int32_t* bias, int32_t rows, int32_t in,
                                int64_t max_abs_in) {
  const int64_t limit = (int64_t)INT32_MAX - (int64_t)in * 127 * max_abs_in;
  const size_t n = (size_t)rows * (size_t)in;
  size_t i;
  int32_t r;
  if (w == NULL) return 0;
  for (i = 0; i < n; ++i)
    if (w[i] == INT8_MIN) return 0;
  if (bias != NULL)
    for (r = 0; r < rows; ++r)
      if (bias[r] > limit || bias[r] < -limit) return 0;
  return 1;
}

#endif /* ARMLOOP_NN_VALIDATE_H */
