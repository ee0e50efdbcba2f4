/* Dense layers (docs/nn_runtime.md, "dense_s8 and dense_s8_s32"):
 *   f32:    out = W in + b;
 *   s8_s32: acc[c] = b_q[c] + sum_k W_q[c,k] in[k]   (int32);
 *   s8:     out[c] = sat8(requantize(acc[c], mult[c], shift[c])).
 * dense_s8 keeps the accumulators on the stack in blocks of 64 rows. */
#include "nn_fixed.h"
#include "nn_kernels.h"

#define DENSE_BLOCK 64

void armloop_nn_dense_f32_with(const armloop_nn_kernels* k, const armloop_nn_dense_f32_params* p, const float* in,
                               float* out) {
  k->mv_f32(p->weight, p->out_features, p->in_features, in, p->bias, out);
}

void armloop_nn_dense_s8_s32_with(const armloop_nn_kernels* k, const armloop_nn_dense_s8_params* p,
                                  const int8_t* in, int32_t* out) {
  k->mv_s8(p->weight, p->out_features, p->in_features, in, p->bias, out);
}

void armloop_nn_dense_s8_with(const armloop_nn_kernels* k, const armloop_nn_dense_s8_params* p, const int8_t* in,
                              int8_t* out) {
  int32_t acc[DENSE_BLOCK];
  int32_t r0;
  for (r0 = 0; r0 < p->out_features; r0 += DENSE_BLOCK) {
    const int32_t nr = p->out_features - r0 < DENSE_BLOCK ? p->out_features - r0 : DENSE_BLOCK;
    int32_t i;
    k->mv_s8(p->weight + (size_t)r0 * (size_t)p->in_features, nr, p->in_features, in,
             p->bias != NULL ? p->bias + r0 : NULL, acc);
    for (i = 0; i < nr; ++i)
      out[r0 + i] = armloop_nn_sat8(armloop_nn_requantize(acc[i], p->multiplier[r0 + i], p->shift[r0 + i]));
  }
}

void armloop_nn_dense_f32(const armloop_nn_dense_f32_params* p, const float* in, float* out) {
  armloop_nn_dense_f32_with(ARMLOOP_NN_DEFAULT_KERNELS, p, in, out);
}

void armloop_nn_dense_s8(const armloop_nn_dense_s8_params* p, const int8_t* in, int8_t* out) {
  armloop_nn_dense_s8_with(ARMLOOP_NN_DEFAULT_KERNELS, p, in, out);
}

void armloop_nn_dense_s8_s32(const armloop_nn_dense_s8_params* p, const int8_t* in, int32_t* out) {
  armloop_nn_dense_s8_s32_with(ARMLOOP_NN_DEFAULT_KERNELS, p, in, out);
}
