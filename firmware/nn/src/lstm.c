/* One LSTM step, float32 and int8 (docs/nn_runtime.md, "float32 path" and
 * "lstm_step_s8"). Gate rows i, f, g, o (PyTorch order). Every gate row is
 * computed from the previous h before any unit is updated: the matrix
 * products fill the scratch first, then h and c change in place. */
#include "nn_fixed.h"
#include "nn_kernels.h"

/* ---- float32 -------------------------------------------------------------
 * scratch: gates float[4H] | tanh(c) float[H]                               */

size_t armloop_nn_lstm_step_f32_buffer_size(const armloop_nn_lstm_f32_params* p) {
  const size_t h = (size_t)p->hidden_size;
  return ARMLOOP_NN_ALIGN_UP(4 * h * sizeof(float)) + ARMLOOP_NN_ALIGN_UP(h * sizeof(float));
}

void armloop_nn_lstm_step_f32_with(const armloop_nn_kernels* k, const armloop_nn_lstm_f32_params* p, const float* x,
                                   float* h, float* c, void* scratch) {
  const int32_t H = p->hidden_size;
  float* g = (float*)scratch;
  float* tc = (float*)(void*)((char*)scratch + ARMLOOP_NN_ALIGN_UP(4 * (size_t)H * sizeof(float)));
  const float* gi = g;
  const float* gf = g + H;
  const float* gg = g + 2 * H;
  const float* go = g + 3 * H;
  int32_t j;
  k->mv_f32(p->weight_ih, 4 * H, p->input_size, x, p->bias, g); /* W_ih x + b */
  k->mv_f32(p->weight_hh, 4 * H, H, h, g, g);                   /* ... + W_hh h */
  k->sigmoid_f32(g, g, 2 * H);                                  /* i, f */
  k->tanh_f32(g + 2 * H, g + 2 * H, H);                         /* g */
  k->sigmoid_f32(g + 3 * H, g + 3 * H, H);                      /* o */
  for (j = 0; j < H; ++j) c[j] = gf[j] * c[j] + gi[j] * gg[j];
  k->tanh_f32(c, tc, H);
  for (j = 0; j < H; ++j) h[j] = go[j] * tc[j];
}

void armloop_nn_lstm_step_f32(const armloop_nn_lstm_f32_params* p, const float* x, float* h, float* c,
                              void* scratch) {
  armloop_nn_lstm_step_f32_with(ARMLOOP_NN_DEFAULT_KERNELS, p, x, h, c, scratch);
}

/* ---- int8 ----------------------------------------------------------------
 * scratch: ax int32[4H] | ah int32[4H] | gates int16[4H] | tanh(c) int16[H] */

size_t armloop_nn_lstm_step_s8_buffer_size(const armloop_nn_lstm_s8_params* p) {
  const size_t h = (size_t)p->hidden_size;
  return 2 * ARMLOOP_NN_ALIGN_UP(4 * h * sizeof(int32_t)) + ARMLOOP_NN_ALIGN_UP(4 * h * sizeof(int16_t)) +
         ARMLOOP_NN_ALIGN_UP(h * sizeof(int16_t));
}

void armloop_nn_lstm_step_s8_with(const armloop_nn_kernels* k, const armloop_nn_lstm_s8_params* p,
                                  const int8_t* x, int8_t* h_q, int16_t* c_q11, void* scratch) {
  const int32_t H = p->hidden_size;
  const size_t acc_bytes = ARMLOOP_NN_ALIGN_UP(4 * (size_t)H * sizeof(int32_t));
  int32_t* ax = (int32_t*)scratch;
  int32_t* ah = (int32_t*)(void*)((char*)scratch + acc_bytes);
  int16_t* g = (int16_t*)(void*)((char*)scratch + 2 * acc_bytes);
  int16_t* tc = (int16_t*)(void*)((char*)g + ARMLOOP_NN_ALIGN_UP(4 * (size_t)H * sizeof(int16_t)));
  const int16_t* gi = g;
  const int16_t* gf = g + H;
  const int16_t* gg = g + 2 * H;
  const int16_t* go = g + 3 * H;
  int32_t j;
  k->mv_s8(p->weight_ih, 4 * H, p->input_size, x, p->bias, ax); /* bias_q + W_ih x  (s_wih s_x) */
  k->mv_s8(p->weight_hh, 4 * H, H, h_q, NULL, ah);             /* W_hh h           (s_whh s_h) */
  /* g = sat16(requantize(ax) + requantize(ah)), Q4.11 */
  k->requant2_sat16(ax, p->ih_multiplier, p->ih_shift, ah, p->hh_multiplier, p->hh_shift, g, 4 * H);
  k->sigmoid_q15(g, g, 2 * H);          /* i, f: Q0.15 */
  k->tanh_q15(g + 2 * H, g + 2 * H, H); /* g */
  k->sigmoid_q15(g + 3 * H, g + 3 * H, H);
  for (j = 0; j < H; ++j) {
    /* Q15 * Q11 -> Q11 and Q15 * Q15 -> Q11, int32 products */
    const int32_t fc = armloop_nn_rshift_round32((int32_t)gf[j] * (int32_t)c_q11[j], 15);
    const int32_t ig = armloop_nn_rshift_round32((int32_t)gi[j] * (int32_t)gg[j], 19);
    c_q11[j] = armloop_nn_sat16((int64_t)fc + ig);
  }
  k->tanh_q15(c_q11, tc, H);
  for (j = 0; j < H; ++j) {
    const int32_t h15 = armloop_nn_rshift_round32((int32_t)go[j] * (int32_t)tc[j], 15);
    h_q[j] = armloop_nn_sat8(armloop_nn_rshift_round32(h15, 8));
  }
}

void armloop_nn_lstm_step_s8(const armloop_nn_lstm_s8_params* p, const int8_t* x, int8_t* h_q, int16_t* c_q11,
                             void* scratch) {
  armloop_nn_lstm_step_s8_with(ARMLOOP_NN_DEFAULT_KERNELS, p, x, h_q, c_q11, scratch);
}
