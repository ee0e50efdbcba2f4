/* sigmoid_q15 / tanh_q15: Q4.11 in, Q0.15 out, by linear interpolation in the
 * 513-entry tables of activation_tables.c (docs/nn_runtime.md, "Activation
 * tables"): u = v + 32768, i = u >> 7, f = u & 127,
 * y = T[i] + rshift_round((T[i+1] - T[i]) * f, 7). */
#include "armloop_nn/armloop_nn.h"
#include "nn_activation.h"
#include "nn_fixed.h"

static int16_t interp(const int16_t* t, int16_t v) {
  const int32_t u = (int32_t)v + 32768; /* 0..65535 */
  const int32_t i = u >> 7;             /* 0..511 */
  const int32_t f = u & 127;
  const int32_t t0 = t[i];
  return (int16_t)(t0 + armloop_nn_rshift_round32((t[i + 1] - t0) * f, 7));
}

int16_t armloop_nn_sigmoid_q15(int16_t v_q11) { return interp(armloop_nn_sigmoid_table, v_q11); }

int16_t armloop_nn_tanh_q15(int16_t v_q11) { return interp(armloop_nn_tanh_table, v_q11); }
