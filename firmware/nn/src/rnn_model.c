/* Whole networks, one step per control tick (docs/nn_runtime.md, "Shapes
 * and layout", "Quantising the input", "The whole s8 network"):
 *   z = (x - input_mean) * input_inv_std            (double)
 *   rnn step (state carried) -> h -> fc -> head      (float32 / int8)
 *   tau = y * output_std + output_mean               (double)
 * int8: x_q = clamp(floor(z / s_x + 0.5), -128, 127) in double; the head
 * gives int32 accumulators, tau = acc * out_scale * output_std + output_mean
 * (evaluated left to right in double, no contraction).
 *
 * A non-finite input (x, or the z it normalises to) gives
 * ARMLOOP_NN_BAD_INPUT: zeros out, the state untouched.
 *
 * State layouts (each part 64-byte aligned):
 *   f32 LSTM: h float[H] | c float[H];       f32 GRU: h float[H]
 *   s8 LSTM:  h_q int8[H] | c int16[H] (Q4.11); s8 GRU: h15 int16[H] (Q0.15)
 */
#include <float.h>
#include <math.h>
#include <string.h>

#include "nn_fixed.h"
#include "nn_kernels.h"
#include "nn_validate.h"

#define A(n) ARMLOOP_NN_ALIGN_UP(n)

/* ---- validation helpers -------------------------------------------------- */

static int dense_f32_ok(const armloop_nn_dense_f32_params* p, int32_t in, int32_t out) {
  return p->in_features == in && p->out_features == out && nn_finite_f(p->weight, (size_t)in * (size_t)out) &&
         nn_finite_f(p->bias, (size_t)out);
}

static int dense_s8_ok(const armloop_nn_dense_s8_params* p, int32_t in, int32_t out, int requantised) {
  if (p->in_features != in || p->out_features != out || p->bias == NULL) return 0;
  if (!nn_s8_rows_ok(p->weight, p->bias, out, in, 128)) return 0;
  return !requantised || nn_requant_ok(p->multiplier, p->shift, out);
}

/* ---- float32 ------------------------------------------------------------- */

armloop_nn_status armloop_nn_rnn_f32_validate(const armloop_nn_rnn_f32_model* m) {
  int32_t I, H;
  if (m == NULL) return ARMLOOP_NN_BAD_MODEL;
  I = m->input_size;
  H = m->hidden_size;
  if (!nn_dim_ok(I) || !nn_dim_ok(H) || !nn_dim_ok(m->fc_size) || !nn_dim_ok(m->output_size))
    return ARMLOOP_NN_BAD_MODEL;
  if (!nn_norm_ok(I, m->output_size, m->input_mean, m->input_inv_std, m->output_mean, m->output_std))
    return ARMLOOP_NN_BAD_MODEL;
  if (m->cell == ARMLOOP_NN_CELL_LSTM) {
    const armloop_nn_lstm_f32_params* p = m->lstm;
    if (p == NULL || m->gru != NULL) return ARMLOOP_NN_BAD_MODEL;
    if (p->input_size != I || p->hidden_size != H || !nn_finite_f(p->weight_ih, 4 * (size_t)H * (size_t)I) ||
        !nn_finite_f(p->weight_hh, 4 * (size_t)H * (size_t)H) || !nn_finite_f(p->bias, 4 * (size_t)H))
      return ARMLOOP_NN_BAD_MODEL;
  } else if (m->cell == ARMLOOP_NN_CELL_GRU) {
    const armloop_nn_gru_f32_params* p = m->gru;
    if (p == NULL || m->lstm != NULL) return ARMLOOP_NN_BAD_MODEL;
    if (p->input_size != I || p->hidden_size != H || !nn_finite_f(p->weight_ih, 3 * (size_t)H * (size_t)I) ||
        !nn_finite_f(p->weight_hh, 3 * (size_t)H * (size_t)H) || !nn_finite_f(p->bias_ih, 3 * (size_t)H) ||
        !nn_finite_f(p->bias_hh, 3 * (size_t)H))
      return ARMLOOP_NN_BAD_MODEL;
  } else {
    return ARMLOOP_NN_BAD_MODEL;
  }
  if (!dense_f32_ok(&m->fc, H, m->fc_size) || !dense_f32_ok(&m->head, m->fc_size, m->output_size))
    return ARMLOOP_NN_BAD_MODEL;
  return ARMLOOP_NN_OK;
}

size_t armloop_nn_rnn_f32_state_size(const armloop_nn_rnn_f32_model* m) {
  const size_t h = A((size_t)m->hidden_size * sizeof(float));
  return m->cell == ARMLOOP_NN_CELL_LSTM ? 2 * h : h;
}

/* scratch: z float[I] | fc float[F] | y float[O] | rnn step scratch */
static size_t f32_head_bytes(const armloop_nn_rnn_f32_model* m) {
  return A((size_t)m->input_size * sizeof(float)) + A((size_t)m->fc_size * sizeof(float)) +
         A((size_t)m->output_size * sizeof(float));
}

size_t armloop_nn_rnn_f32_buffer_size(const armloop_nn_rnn_f32_model* m) {
  const size_t rnn = m->cell == ARMLOOP_NN_CELL_LSTM ? armloop_nn_lstm_step_f32_buffer_size(m->lstm)
                                                     : armloop_nn_gru_step_f32_buffer_size(m->gru);
  return f32_head_bytes(m) + rnn;
}

void armloop_nn_rnn_f32_reset(const armloop_nn_rnn_f32_model* m, void* state) {
  memset(state, 0, armloop_nn_rnn_f32_state_size(m));
}

armloop_nn_status armloop_nn_rnn_f32_step_with(const armloop_nn_kernels* k, const armloop_nn_rnn_f32_model* m,
                                               void* state, void* scratch, const double* x, double* tau) {
  char* s = (char*)scratch;
  float* z = (float*)(void*)s;
  float* fc = (float*)(void*)(s + A((size_t)m->input_size * sizeof(float)));
  float* y = (float*)(void*)((char*)fc + A((size_t)m->fc_size * sizeof(float)));
  void* rnn_scratch = s + f32_head_bytes(m);
  float* h = (float*)state;
  int32_t i;
  int bad = 0;
  for (i = 0; i < m->input_size; ++i) {
    const double zi = (x[i] - m->input_mean[i]) * m->input_inv_std[i];
    if (!isfinite(x[i]) || !(fabs(zi) <= (double)FLT_MAX)) { /* also catches NaN */
      bad = 1;
      z[i] = 0.0f;
    } else {
      z[i] = (float)zi;
    }
  }
  if (bad) {
    for (i = 0; i < m->output_size; ++i) tau[i] = 0.0;
    return ARMLOOP_NN_BAD_INPUT;
  }
  if (m->cell == ARMLOOP_NN_CELL_LSTM) {
    float* c = (float*)(void*)((char*)state + A((size_t)m->hidden_size * sizeof(float)));
    armloop_nn_lstm_step_f32_with(k, m->lstm, z, h, c, rnn_scratch);
  } else {
    armloop_nn_gru_step_f32_with(k, m->gru, z, h, rnn_scratch);
  }
  armloop_nn_dense_f32_with(k, &m->fc, h, fc);
  armloop_nn_dense_f32_with(k, &m->head, fc, y);
  for (i = 0; i < m->output_size; ++i) tau[i] = (double)y[i] * m->output_std[i] + m->output_mean[i];
  return ARMLOOP_NN_OK;
}

armloop_nn_status armloop_nn_rnn_f32_step(const armloop_nn_rnn_f32_model* m, void* state, void* scratch,
                                          const double* x, double* tau) {
  return armloop_nn_rnn_f32_step_with(ARMLOOP_NN_DEFAULT_KERNELS, m, state, scratch, x, tau);
}

/* ---- int8 ----------------------------------------------------------------- */

armloop_nn_status armloop_nn_rnn_s8_validate(const armloop_nn_rnn_s8_model* m) {
  int32_t I, H, G;
  if (m == NULL) return ARMLOOP_NN_BAD_MODEL;
  I = m->input_size;
  H = m->hidden_size;
  if (!nn_dim_ok(I) || !nn_dim_ok(H) || !nn_dim_ok(m->fc_size) || !nn_dim_ok(m->output_size))
    return ARMLOOP_NN_BAD_MODEL;
  if (!nn_norm_ok(I, m->output_size, m->input_mean, m->input_inv_std, m->output_mean, m->output_std) ||
      !nn_finite_d(m->head_out_scale, m->output_size))
    return ARMLOOP_NN_BAD_MODEL;
  if (!isfinite(m->input_scale) || !(m->input_scale > 0.0)) return ARMLOOP_NN_BAD_MODEL;
  if (m->cell == ARMLOOP_NN_CELL_LSTM) {
    const armloop_nn_lstm_s8_params* p = m->lstm;
    if (p == NULL || m->gru != NULL) return ARMLOOP_NN_BAD_MODEL;
    G = 4 * H;
    if (p->input_size != I || p->hidden_size != H || p->bias == NULL) return ARMLOOP_NN_BAD_MODEL;
    if (!nn_s8_rows_ok(p->weight_ih, p->bias, G, I, 128) || !nn_s8_rows_ok(p->weight_hh, NULL, G, H, 128) ||
        !nn_requant_ok(p->ih_multiplier, p->ih_shift, G) || !nn_requant_ok(p->hh_multiplier, p->hh_shift, G))
      return ARMLOOP_NN_BAD_MODEL;
  } else if (m->cell == ARMLOOP_NN_CELL_GRU) {
    const armloop_nn_gru_s8_params* p = m->gru;
    if (p == NULL || m->lstm != NULL) return ARMLOOP_NN_BAD_MODEL;
    G = 3 * H;
    if (p->input_size != I || p->hidden_size != H || p->bias_ih == NULL || p->bias_hh == NULL)
      return ARMLOOP_NN_BAD_MODEL;
    if (!nn_s8_rows_ok(p->weight_ih, p->bias_ih, G, I, 128) || !nn_s8_rows_ok(p->weight_hh, p->bias_hh, G, H, 128) ||
        !nn_requant_ok(p->ih_multiplier, p->ih_shift, G) || !nn_requant_ok(p->hh_multiplier, p->hh_shift, G))
      return ARMLOOP_NN_BAD_MODEL;
  } else {
    return ARMLOOP_NN_BAD_MODEL;
  }
  if (!dense_s8_ok(&m->fc, H, m->fc_size, 1) || !dense_s8_ok(&m->head, m->fc_size, m->output_size, 0))
    return ARMLOOP_NN_BAD_MODEL;
  return ARMLOOP_NN_OK;
}

size_t armloop_nn_rnn_s8_state_size(const armloop_nn_rnn_s8_model* m) {
  const size_t h = (size_t)m->hidden_size;
  return m->cell == ARMLOOP_NN_CELL_LSTM ? A(h) + A(h * sizeof(int16_t)) : A(h * sizeof(int16_t));
}

/* scratch: x_q int8[I] | h_q int8[H] (GRU) | fc int8[F] | acc int32[O] | rnn step scratch */
static size_t s8_head_bytes(const armloop_nn_rnn_s8_model* m) {
  return A((size_t)m->input_size) + A((size_t)m->hidden_size) + A((size_t)m->fc_size) +
         A((size_t)m->output_size * sizeof(int32_t));
}

size_t armloop_nn_rnn_s8_buffer_size(const armloop_nn_rnn_s8_model* m) {
  const size_t rnn = m->cell == ARMLOOP_NN_CELL_LSTM ? armloop_nn_lstm_step_s8_buffer_size(m->lstm)
                                                     : armloop_nn_gru_step_s8_buffer_size(m->gru);
  return s8_head_bytes(m) + rnn;
}

void armloop_nn_rnn_s8_reset(const armloop_nn_rnn_s8_model* m, void* state) {
  memset(state, 0, armloop_nn_rnn_s8_state_size(m));
}

armloop_nn_status armloop_nn_rnn_s8_step_with(const armloop_nn_kernels* k, const armloop_nn_rnn_s8_model* m,
                                              void* state, void* scratch, const double* x, double* tau,
                                              int32_t* head_acc) {
  const int32_t H = m->hidden_size;
  char* s = (char*)scratch;
  int8_t* x_q = (int8_t*)s;
  int8_t* h_q = (int8_t*)(s + A((size_t)m->input_size)); /* GRU: the fc input */
  int8_t* fc = (int8_t*)((char*)h_q + A((size_t)H));
  int32_t* acc = (int32_t*)(void*)((char*)fc + A((size_t)m->fc_size));
  void* rnn_scratch = s + s8_head_bytes(m);
  const int8_t* fc_in = h_q;
  int32_t i;
  int bad = 0;
  for (i = 0; i < m->input_size; ++i) {
    const double zi = (x[i] - m->input_mean[i]) * m->input_inv_std[i];
    if (!isfinite(x[i]) || !isfinite(zi)) {
      bad = 1;
      x_q[i] = 0;
    } else {
      /* floor(v + 0.5), clamped in double before the conversion (v may be +-inf) */
      double q = floor(zi / m->input_scale + 0.5);
      if (q < -128.0) q = -128.0;
      if (q > 127.0) q = 127.0;
      x_q[i] = (int8_t)q;
    }
  }
  if (bad) {
    for (i = 0; i < m->output_size; ++i) {
      tau[i] = 0.0;
      if (head_acc != NULL) head_acc[i] = 0;
    }
    return ARMLOOP_NN_BAD_INPUT;
  }
  if (m->cell == ARMLOOP_NN_CELL_LSTM) {
    int8_t* hs = (int8_t*)state;
    int16_t* c = (int16_t*)(void*)((char*)state + A((size_t)H));
    armloop_nn_lstm_step_s8_with(k, m->lstm, x_q, hs, c, rnn_scratch);
    fc_in = hs; /* LSTM: the state is the fc input */
  } else {
    int16_t* h15 = (int16_t*)state;
    armloop_nn_gru_step_s8_with(k, m->gru, x_q, h15, rnn_scratch);
    for (i = 0; i < H; ++i) h_q[i] = armloop_nn_sat8(armloop_nn_rshift_round32(h15[i], 8));
  }
  armloop_nn_dense_s8_with(k, &m->fc, fc_in, fc);
  armloop_nn_dense_s8_s32_with(k, &m->head, fc, acc);
  for (i = 0; i < m->output_size; ++i) {
    tau[i] = (double)acc[i] * m->head_out_scale[i] * m->output_std[i] + m->output_mean[i];
    if (head_acc != NULL) head_acc[i] = acc[i];
  }
  return ARMLOOP_NN_OK;
}

armloop_nn_status armloop_nn_rnn_s8_step(const armloop_nn_rnn_s8_model* m, void* state, void* scratch,
                                         const double* x, double* tau, int32_t* head_acc) {
  return armloop_nn_rnn_s8_step_with(ARMLOOP_NN_DEFAULT_KERNELS, m, state, scratch, x, tau, head_acc);
}
