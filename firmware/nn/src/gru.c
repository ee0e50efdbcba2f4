/* One GRU step, float32 and int8 (docs/nn_runtime.md, "float32 path" and
 * "gru_step_s8"). Gate rows r, z, n (PyTorch order):
 *   r = sigmoid(W_ir x + b_ir + W_hr h + b_hr), z likewise,
 *   n = tanh(W_in x + b_in + r * (W_hn h + b_hn)),
 *   h = (1 - z) n + z h.
 * The matrix products use the previous h and fill the scratch before h
 * changes in place. */
#include "nn_fixed.h"
#include "nn_kernels.h"

/* ---- float32 -------------------------------------------------------------
 * scratch: gx float[3H] | gh float[3H]                                      */

size_t armloop_nn_gru_step_f32_buffer_size(const armloop_nn_gru_f32_params* p) {
  return 2 * ARMLOOP_NN_ALIGN_UP(3 * (size_t)p->hidden_size * sizeof(float));
}

void armloop_nn_gru_step_f32_with(const armloop_nn_kernels* k, const armloop_nn_gru_f32_params* p, const float* x,
                                  float* h, void* scratch) {
  const int32_t H = p->hidden_size;
  float* gx = (float*)scratch;
  float* gh = (float*)(void*)((char*)scratch + ARMLOOP_NN_ALIGN_UP(3 * (size_t)H * sizeof(float)));
  const float* r = gx;
  const float* z = gx + H;
  float* n = gx + 2 * H;
  int32_t j;
  k->mv_f32(p->weight_ih, 3 * H, p->input_size, x, p->bias_ih, gx);
  k->mv_f32(p->weight_hh, 3 * H, H, h, p->bias_hh, gh);
  for (j = 0; j < 2 * H; ++j) gx[j] = gx[j] + gh[j];
  k->sigmoid_f32(gx, gx, 2 * H); /* r, z */
  for (j = 0; j < H; ++j) n[j] = n[j] + r[j] * gh[2 * H + j];
  k->tanh_f32(n, n, H);
  for (j = 0; j < H; ++j) h[j] = (1.0f - z[j]) * n[j] + z[j] * h[j];
}

void armloop_nn_gru_step_f32(const armloop_nn_gru_f32_params* p, const float* x, float* h, void* scratch) {
  armloop_nn_gru_step_f32_with(ARMLOOP_NN_DEFAULT_KERNELS, p, x, h, scratch);
}

/* ---- int8 ----------------------------------------------------------------
 * scratch: ax int32[3H] | ah int32[3H] | r, z int16[2H] | n int16[H] | h_q int8[H] */

size_t armloop_nn_gru_step_s8_buffer_size(const armloop_nn_gru_s8_params* p) {
  const size_t h = (size_t)p->hidden_size;
  return 2 * ARMLOOP_NN_ALIGN_UP(3 * h * sizeof(int32_t)) + ARMLOOP_NN_ALIGN_UP(2 * h * sizeof(int16_t)) +
         ARMLOOP_NN_ALIGN_UP(h * sizeof(int16_t)) + ARMLOOP_NN_ALIGN_UP(h);
}

void armloop_nn_gru_step_s8_with(const armloop_nn_kernels* k, const armloop_nn_gru_s8_params* p, const int8_t* x,
                                 int16_t* h_q15, void* scratch) {
  const int32_t H = p->hidden_size;
  const size_t acc_bytes = ARMLOOP_NN_ALIGN_UP(3 * (size_t)H * sizeof(int32_t));
  int32_t* ax = (int32_t*)scratch;
  int32_t* ah = (int32_t*)(void*)((char*)scratch + acc_bytes);
  int16_t* rz = (int16_t*)(void*)((char*)scratch + 2 * acc_bytes);
  int16_t* n = (int16_t*)(void*)((char*)rz + ARMLOOP_NN_ALIGN_UP(2 * (size_t)H * sizeof(int16_t)));
  int8_t* h_q = (int8_t*)(void*)((char*)n + ARMLOOP_NN_ALIGN_UP((size_t)H * sizeof(int16_t)));
  const int16_t* r = rz;
  const int16_t* z = rz + H;
  int32_t j;
  /* the matmul input: h_q = sat8(rshift_round(h15, 8)) */
  for (j = 0; j < H; ++j) h_q[j] = armloop_nn_sat8(armloop_nn_rshift_round32(h_q15[j], 8));
  k->mv_s8(p->weight_ih, 3 * H, p->input_size, x, p->bias_ih, ax); /* s_wih s_x */
  k->mv_s8(p->weight_hh, 3 * H, H, h_q, p->bias_hh, ah);          /* s_whh s_h */
  /* r, z = sigmoid(sat16(gx + gh)), gx/gh requantised to Q4.11 (not saturated) */
  k->requant2_sat16(ax, p->ih_multiplier, p->ih_shift, ah, p->hh_multiplier, p->hh_shift, rz, 2 * H);
  k->sigmoid_q15(rz, rz, 2 * H);
  /* n = tanh(sat16(gx_n + rshift_round(r * sat16(gh_n), 15))) */
  k->gru_n_sat16(ax + 2 * H, p->ih_multiplier + 2 * H, p->ih_shift + 2 * H, ah + 2 * H, p->hh_multiplier + 2 * H,
                 p->hh_shift + 2 * H, r, n, H);
  k->tanh_q15(n, n, H);
  /* h = n + rshift_round(z (h - n), 15), clamped to +-32767: (1 - z) n + z h */
  for (j = 0; j < H; ++j) {
    const int32_t nj = n[j];
    const int32_t d = armloop_nn_rshift_round32((int32_t)z[j] * ((int32_t)h_q15[j] - nj), 15);
    h_q15[j] = (int16_t)armloop_nn_clamp32((int64_t)nj + d, -32767, 32767);
  }
}

void armloop_nn_gru_step_s8(const armloop_nn_gru_s8_params* p, const int8_t* x, int16_t* h_q15, void* scratch) {
  armloop_nn_gru_step_s8_with(ARMLOOP_NN_DEFAULT_KERNELS, p, x, h_q15, scratch);
}
