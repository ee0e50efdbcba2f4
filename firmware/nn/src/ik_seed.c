/* IK seed network: target position -> joint angles, a chain of MLP stages
 * (armloop_nn.h, "IK seed network"; docs/ik.md). The dense layers are the
 * runtime's own kernels; the int8 arithmetic is that of docs/nn_runtime.md
 * (requantisation, sat8, dense_s8 / dense_s8_s32 accumulators) with ReLU
 * between layers and an int16 stage input (the first layer's 3-10 inputs
 * summed here in int32), mirrored by trainer/armloop/ik/seed_intref.py bit
 * for bit.
 *
 * Scratch layout (each part 64-byte aligned, w = widest stage input or layer):
 *   f32: q double[n_joints] | a float[w] | b float[w]
 *   s8:  q double[n_joints] | x int16[w] | h int8[w] | acc int32[w]
 * The joint values travel between stages in double so both precisions and
 * the Python references see the same stage inputs. */
#include <float.h>
#include <math.h>

#include "nn_fixed.h"
#include "nn_kernels.h"
#include "nn_validate.h"

#define A(n) ARMLOOP_NN_ALIGN_UP(n)

/* ---- validation (set-up time) -------------------------------------------- */

/* Joint bookkeeping shared by both precisions: input joints already written,
 * output joints in range and written once. `written` is a bit set. */
static int joints_ok(int32_t n_joints, int32_t n_inputs, int32_t n_outputs, const int32_t* in_j, const int32_t* out_j,
                     uint32_t* written) {
  int32_t i;
  if (n_inputs < 3 || !nn_dim_ok(n_inputs) || !nn_dim_ok(n_outputs) || out_j == NULL) return 0;
  if (n_inputs > 3 && in_j == NULL) return 0;
  for (i = 0; i < n_inputs - 3; ++i)
    if (in_j[i] < 0 || in_j[i] >= n_joints || !(*written & (UINT32_C(1) << in_j[i]))) return 0;
  for (i = 0; i < n_outputs; ++i) {
    if (out_j[i] < 0 || out_j[i] >= n_joints || (*written & (UINT32_C(1) << out_j[i]))) return 0;
    *written |= UINT32_C(1) << out_j[i];
  }
  return 1;
}

static int limits_ok(int32_t n, const double* q_default, const double* lo, const double* hi) {
  int32_t i;
  if (n < 1 || n > ARMLOOP_NN_IK_MAX_JOINTS) return 0;
  if (!nn_finite_d(q_default, n) || !nn_finite_d(lo, n) || !nn_finite_d(hi, n)) return 0;
  for (i = 0; i < n; ++i)
    if (!(lo[i] <= hi[i])) return 0;
  return 1;
}

/* An int8 layer of `max_abs_in`-bounded input (int16 stage input or int8
 * hidden): the accumulator cannot leave int32. limit <= 0 (too wide a layer
 * for that input) would let a zero bias through nn_s8_rows_ok, so it is
 * refused here. */
static int s8_layer_ok(const armloop_nn_dense_s8_params* p, int requantised, int64_t max_abs_in) {
  const int64_t limit = (int64_t)INT32_MAX - (int64_t)p->in_features * 127 * max_abs_in;
  if (!nn_dim_ok(p->in_features) || !nn_dim_ok(p->out_features) || p->bias == NULL || limit <= 0) return 0;
  if (!nn_s8_rows_ok(p->weight, p->bias, p->out_features, p->in_features, max_abs_in)) return 0;
  return !requantised || nn_requant_ok(p->multiplier, p->shift, p->out_features);
}

/* What both precisions check of the model and of each stage (the f32 and s8
 * structs share these fields but not a type, hence the macros). */
#define IK_SEED_MODEL_OK(m) \
  ((m)->stages != NULL && (m)->n_stages >= 1 && limits_ok((m)->n_joints, (m)->q_default, (m)->q_lower, (m)->q_upper))
#define IK_SEED_STAGE_OK(m, st, written)                                                                            \
  (joints_ok((m)->n_joints, (st)->n_inputs, (st)->n_outputs, (st)->input_joints, (st)->output_joints, (written)) && \
   nn_norm_ok((st)->n_inputs, (st)->n_outputs, (st)->input_mean, (st)->input_inv_std, (st)->output_mean,            \
              (st)->output_std) &&                                                                                  \
   (st)->n_layers >= 1 && (st)->layers != NULL)

armloop_nn_status armloop_nn_ik_seed_f32_validate(const armloop_nn_ik_seed_f32_model* m) {
  uint32_t written = 0;
  uint16_t s;
  if (m == NULL || !IK_SEED_MODEL_OK(m)) return ARMLOOP_NN_BAD_MODEL;
  for (s = 0; s < m->n_stages; ++s) {
    const armloop_nn_ik_seed_f32_stage* st = &m->stages[s];
    int32_t l, width;
    if (!IK_SEED_STAGE_OK(m, st, &written)) return ARMLOOP_NN_BAD_MODEL;
    width = st->n_inputs;
    for (l = 0; l < st->n_layers; ++l) {
      const armloop_nn_dense_f32_params* p = &st->layers[l];
      if (p->in_features != width || !nn_dim_ok(p->out_features) ||
          !nn_finite_f(p->weight, (size_t)p->in_features * (size_t)p->out_features) ||
          !nn_finite_f(p->bias, (size_t)p->out_features))
        return ARMLOOP_NN_BAD_MODEL;
      width = p->out_features;
    }
    if (width != st->n_outputs) return ARMLOOP_NN_BAD_MODEL;
  }
  return ARMLOOP_NN_OK;
}

armloop_nn_status armloop_nn_ik_seed_s8_validate(const armloop_nn_ik_seed_s8_model* m) {
  uint32_t written = 0;
  uint16_t s;
  if (m == NULL || !IK_SEED_MODEL_OK(m)) return ARMLOOP_NN_BAD_MODEL;
  for (s = 0; s < m->n_stages; ++s) {
    const armloop_nn_ik_seed_s8_stage* st = &m->stages[s];
    int32_t l, width;
    if (!IK_SEED_STAGE_OK(m, st, &written) || !nn_finite_d(st->out_scale, st->n_outputs) ||
        !isfinite(st->input_scale) || !(st->input_scale > 0.0))
      return ARMLOOP_NN_BAD_MODEL;
    width = st->n_inputs;
    for (l = 0; l < st->n_layers; ++l) {
      const armloop_nn_dense_s8_params* p = &st->layers[l];
      /* layer 0 reads the int16 stage input (|x| <= 32768), the others int8 (|x| <= 128) */
      if (p->in_features != width || !s8_layer_ok(p, l + 1 < st->n_layers, l == 0 ? 32768 : 128))
        return ARMLOOP_NN_BAD_MODEL;
      width = p->out_features;
    }
    if (width != st->n_outputs) return ARMLOOP_NN_BAD_MODEL;
  }
  return ARMLOOP_NN_OK;
}

/* ---- sizes ----------------------------------------------------------------- */

static int32_t max_i(int32_t a, int32_t b) { return a > b ? a : b; }

/* Widest stage input or layer output: the length of each scratch buffer.
 * Both stage types have n_inputs, n_layers and layers[].out_features. */
#define IK_SEED_WIDTH_BODY(m)                                                                          \
  int32_t w = 1, l;                                                                                    \
  uint16_t s;                                                                                          \
  for (s = 0; s < (m)->n_stages; ++s) {                                                                \
    w = max_i(w, (m)->stages[s].n_inputs);                                                             \
    for (l = 0; l < (m)->stages[s].n_layers; ++l) w = max_i(w, (m)->stages[s].layers[l].out_features); \
  }                                                                                                    \
  return w

static int32_t f32_width(const armloop_nn_ik_seed_f32_model* m) { IK_SEED_WIDTH_BODY(m); }
static int32_t s8_width(const armloop_nn_ik_seed_s8_model* m) { IK_SEED_WIDTH_BODY(m); }

size_t armloop_nn_ik_seed_f32_buffer_size(const armloop_nn_ik_seed_f32_model* m) {
  const size_t w = (size_t)f32_width(m);
  return A((size_t)m->n_joints * sizeof(double)) + 2 * A(w * sizeof(float));
}

size_t armloop_nn_ik_seed_s8_buffer_size(const armloop_nn_ik_seed_s8_model* m) {
  const size_t w = (size_t)s8_width(m);
  return A((size_t)m->n_joints * sizeof(double)) + A(w * sizeof(int16_t)) + A(w) + A(w * sizeof(int32_t));
}

/* ---- run (real-time) ------------------------------------------------------- */

/* First layer: int8 weights x int16 input, summed in int32 (validated: no
 * overflow for any input). 3..35 inputs: a plain loop beats the kernels. */
static void dense_s16_s32(const armloop_nn_dense_s8_params* p, const int16_t* x, int32_t* acc) {
  int32_t r, c;
  for (r = 0; r < p->out_features; ++r) {
    const int8_t* w = p->weight + (size_t)r * (size_t)p->in_features;
    int32_t a = p->bias[r];
    for (c = 0; c < p->in_features; ++c) a += (int32_t)w[c] * (int32_t)x[c];
    acc[r] = a;
  }
}

static double clampd(double v, double lo, double hi) { return v < lo ? lo : (v > hi ? hi : v); }

/* Stage input k in double: the target for k < 3, else an earlier joint. */
static double stage_input(int32_t k, const float target_m[3], const int32_t* in_j, const double* q) {
  return k < 3 ? (double)target_m[k] : q[in_j[k - 3]];
}

static armloop_nn_status bad_target(uint16_t n_joints, const double* q_default, float* q_rad) {
  uint16_t j;
  for (j = 0; j < n_joints; ++j) q_rad[j] = (float)q_default[j];
  return ARMLOOP_NN_BAD_INPUT;
}

static int target_finite(const float target_m[3]) {
  return isfinite(target_m[0]) && isfinite(target_m[1]) && isfinite(target_m[2]);
}

armloop_nn_status armloop_nn_ik_seed_f32_run(const armloop_nn_ik_seed_f32_model* m, void* scratch,
                                             const float target_m[3], float* q_rad) {
  const armloop_nn_kernels* k = ARMLOOP_NN_DEFAULT_KERNELS;
  const size_t w = (size_t)f32_width(m);
  char* s = (char*)scratch;
  double* q = (double*)(void*)s;
  float* buf_a = (float*)(void*)(s + A((size_t)m->n_joints * sizeof(double)));
  float* buf_b = (float*)(void*)((char*)buf_a + A(w * sizeof(float)));
  uint16_t st_i, j;
  if (!target_finite(target_m)) return bad_target(m->n_joints, m->q_default, q_rad);
  for (j = 0; j < m->n_joints; ++j) q[j] = m->q_default[j];
  for (st_i = 0; st_i < m->n_stages; ++st_i) {
    const armloop_nn_ik_seed_f32_stage* st = &m->stages[st_i];
    float* in = buf_a;
    float* out = buf_b;
    int32_t i, l;
    for (i = 0; i < st->n_inputs; ++i) {
      const double z = (stage_input(i, target_m, st->input_joints, q) - st->input_mean[i]) * st->input_inv_std[i];
      if (!(fabs(z) <= (double)FLT_MAX)) return bad_target(m->n_joints, m->q_default, q_rad);
      in[i] = (float)z;
    }
    for (l = 0; l < st->n_layers; ++l) {
      const armloop_nn_dense_f32_params* p = &st->layers[l];
      float* tmp;
      armloop_nn_dense_f32_with(k, p, in, out);
      if (l + 1 < st->n_layers)
        for (i = 0; i < p->out_features; ++i) out[i] = out[i] > 0.0f ? out[i] : 0.0f;
      tmp = in;
      in = out;
      out = tmp;
    }
    for (i = 0; i < st->n_outputs; ++i) {
      const int32_t jj = st->output_joints[i];
      q[jj] = clampd((double)in[i] * st->output_std[i] + st->output_mean[i], m->q_lower[jj], m->q_upper[jj]);
    }
  }
  for (j = 0; j < m->n_joints; ++j) q_rad[j] = (float)q[j];
  return ARMLOOP_NN_OK;
}

armloop_nn_status armloop_nn_ik_seed_s8_run_acc(const armloop_nn_ik_seed_s8_model* m, void* scratch,
                                                const float target_m[3], float* q_rad, int32_t* last_acc) {
  const armloop_nn_kernels* k = ARMLOOP_NN_DEFAULT_KERNELS;
  const size_t w = (size_t)s8_width(m);
  char* s = (char*)scratch;
  double* q = (double*)(void*)s;
  int16_t* x16 = (int16_t*)(void*)(s + A((size_t)m->n_joints * sizeof(double)));
  int8_t* h = (int8_t*)x16 + A(w * sizeof(int16_t));
  int32_t* acc = (int32_t*)(void*)(h + A(w));
  int32_t n_acc = 0;
  uint16_t st_i, j;
  if (!target_finite(target_m)) {
    if (last_acc != NULL)
      for (st_i = 0; st_i < m->n_stages; ++st_i) {
        int32_t i;
        for (i = 0; i < m->stages[st_i].n_outputs; ++i) last_acc[n_acc++] = 0;
      }
    return bad_target(m->n_joints, m->q_default, q_rad);
  }
  for (j = 0; j < m->n_joints; ++j) q[j] = m->q_default[j];
  for (st_i = 0; st_i < m->n_stages; ++st_i) {
    const armloop_nn_ik_seed_s8_stage* st = &m->stages[st_i];
    int32_t i, l;
    for (i = 0; i < st->n_inputs; ++i) {
      const double z = (stage_input(i, target_m, st->input_joints, q) - st->input_mean[i]) * st->input_inv_std[i];
      /* floor(v + 0.5), clamped in double before the conversion (v may be +-inf) */
      double v = floor(z / st->input_scale + 0.5);
      if (v < -32768.0) v = -32768.0;
      if (v > 32767.0) v = 32767.0;
      x16[i] = (int16_t)v;
    }
    dense_s16_s32(&st->layers[0], x16, acc);
    for (l = 1; l < st->n_layers; ++l) {
      /* acc holds layer l-1's accumulators: requantise + ReLU, then layer l */
      const armloop_nn_dense_s8_params* prev = &st->layers[l - 1];
      for (i = 0; i < prev->out_features; ++i) {
        const int8_t y = armloop_nn_sat8(armloop_nn_requantize(acc[i], prev->multiplier[i], prev->shift[i]));
        h[i] = y > 0 ? y : (int8_t)0;
      }
      armloop_nn_dense_s8_s32_with(k, &st->layers[l], h, acc);
    }
    for (i = 0; i < st->n_outputs; ++i) {
      const int32_t jj = st->output_joints[i];
      q[jj] = clampd((double)acc[i] * st->out_scale[i] * st->output_std[i] + st->output_mean[i], m->q_lower[jj],
                     m->q_upper[jj]);
      if (last_acc != NULL) last_acc[n_acc++] = acc[i];
    }
  }
  for (j = 0; j < m->n_joints; ++j) q_rad[j] = (float)q[j];
  return ARMLOOP_NN_OK;
}

armloop_nn_status armloop_nn_ik_seed_s8_run(const armloop_nn_ik_seed_s8_model* m, void* scratch,
                                            const float target_m[3], float* q_rad) {
  return armloop_nn_ik_seed_s8_run_acc(m, scratch, target_m, q_rad, NULL);
}
