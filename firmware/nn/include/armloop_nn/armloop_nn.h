/* armloop NN runtime: plain C99 kernels for the learned inverse dynamics.
 *
 * The arithmetic, bit for bit, is specified in docs/nn_runtime.md and
 * mirrored by trainer/armloop/learn/intref.py. Rules for everything here:
 *   - no malloc, no OS calls, no global mutable state (bare-metal safe);
 *   - the caller owns state and scratch, sized by the *_state_size() and
 *     *_buffer_size() functions, 64-byte aligned;
 *   - parameter structs point at `static const` arrays emitted by the
 *     exporter (`armloop export`) into firmware/models/<name>.h.
 */
#ifndef ARMLOOP_NN_H
#define ARMLOOP_NN_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define ARMLOOP_NN_ALIGNMENT 64

/* Largest layer width the *_validate() functions accept (any of input,
 * hidden, fc, output sizes); keeps every size and int32 bound far from
 * overflow. */
#define ARMLOOP_NN_MAX_FEATURES 16384

/* ---- layers ------------------------------------------------------------ */

typedef struct {
  int32_t in_features;
  int32_t out_features;
  const float* weight; /* [out][in] */
  const float* bias;   /* [out] */
} armloop_nn_dense_f32_params;

typedef struct {
  int32_t in_features;
  int32_t out_features;
  const int8_t* weight;      /* [out][in], per-row symmetric */
  const int32_t* bias;       /* [out], scale s_in * s_w[c] */
  const int32_t* multiplier; /* [out], requantisation to the output scale (dense_s8 only) */
  const int32_t* shift;      /* [out] */
} armloop_nn_dense_s8_params;

typedef struct {
  int32_t input_size;
  int32_t hidden_size;
  const float* weight_ih; /* [4H][I], gates i, f, g, o */
  const float* weight_hh; /* [4H][H] */
  const float* bias;      /* [4H], bias_ih + bias_hh */
} armloop_nn_lstm_f32_params;

typedef struct {
  int32_t input_size;
  int32_t hidden_size;
  const int8_t* weight_ih;      /* [4H][I] */
  const int8_t* weight_hh;      /* [4H][H] */
  const int32_t* bias;          /* [4H], bias_ih + bias_hh at scale s_wih[c] * s_x */
  const int32_t* ih_multiplier; /* [4H], to Q4.11 */
  const int32_t* ih_shift;      /* [4H] */
  const int32_t* hh_multiplier; /* [4H], to Q4.11 */
  const int32_t* hh_shift;      /* [4H] */
} armloop_nn_lstm_s8_params;

typedef struct {
  int32_t input_size;
  int32_t hidden_size;
  const float* weight_ih; /* [3H][I], gates r, z, n */
  const float* weight_hh; /* [3H][H] */
  const float* bias_ih;   /* [3H] */
  const float* bias_hh;   /* [3H] */
} armloop_nn_gru_f32_params;

typedef struct {
  int32_t input_size;
  int32_t hidden_size;
  const int8_t* weight_ih;      /* [3H][I] */
  const int8_t* weight_hh;      /* [3H][H] */
  const int32_t* bias_ih;       /* [3H], scale s_wih[c] * s_x */
  const int32_t* bias_hh;       /* [3H], scale s_whh[c] * s_h */
  const int32_t* ih_multiplier; /* [3H], to Q4.11 */
  const int32_t* ih_shift;
  const int32_t* hh_multiplier; /* [3H], to Q4.11 */
  const int32_t* hh_shift;
} armloop_nn_gru_s8_params;

/* ---- kernels ----------------------------------------------------------- */
/* The kernels trust their parameters (see *_validate()); a dense layer's
 * bias may be NULL (no bias). dense_s8_s32 ignores multiplier / shift. */

void armloop_nn_dense_f32(const armloop_nn_dense_f32_params* p, const float* in, float* out);
void armloop_nn_dense_s8(const armloop_nn_dense_s8_params* p, const int8_t* in, int8_t* out);
void armloop_nn_dense_s8_s32(const armloop_nn_dense_s8_params* p, const int8_t* in, int32_t* out);

/* One step; h and c (LSTM) are the carried state, updated in place. */
size_t armloop_nn_lstm_step_f32_buffer_size(const armloop_nn_lstm_f32_params* p);
void armloop_nn_lstm_step_f32(const armloop_nn_lstm_f32_params* p, const float* x, float* h, float* c,
                              void* scratch);
size_t armloop_nn_lstm_step_s8_buffer_size(const armloop_nn_lstm_s8_params* p);
void armloop_nn_lstm_step_s8(const armloop_nn_lstm_s8_params* p, const int8_t* x, int8_t* h_q, int16_t* c_q11,
                             void* scratch);

size_t armloop_nn_gru_step_f32_buffer_size(const armloop_nn_gru_f32_params* p);
void armloop_nn_gru_step_f32(const armloop_nn_gru_f32_params* p, const float* x, float* h, void* scratch);
size_t armloop_nn_gru_step_s8_buffer_size(const armloop_nn_gru_s8_params* p);
void armloop_nn_gru_step_s8(const armloop_nn_gru_s8_params* p, const int8_t* x, int16_t* h_q15, void* scratch);

/* Q4.11 in, Q0.15 out (docs/nn_runtime.md, "Activation tables"). */
int16_t armloop_nn_sigmoid_q15(int16_t v_q11);
int16_t armloop_nn_tanh_q15(int16_t v_q11);

/* ---- whole networks (what the firmware calls once per tick) ------------ */

typedef enum { ARMLOOP_NN_CELL_LSTM = 1, ARMLOOP_NN_CELL_GRU = 2 } armloop_nn_cell;

typedef struct {
  const char* name; /* model name, the prefix of every symbol in its header */
  armloop_nn_cell cell;
  int32_t input_size;  /* 6 */
  int32_t hidden_size; /* 200 */
  int32_t fc_size;     /* 50 */
  int32_t output_size; /* 2 */
  const double* input_mean;     /* [input_size] */
  const double* input_inv_std;  /* [input_size] */
  const double* output_mean;    /* [output_size], N m */
  const double* output_std;     /* [output_size], N m */
  const armloop_nn_lstm_f32_params* lstm; /* exactly one of lstm / gru is set */
  const armloop_nn_gru_f32_params* gru;
  armloop_nn_dense_f32_params fc;
  armloop_nn_dense_f32_params head;
} armloop_nn_rnn_f32_model;

typedef struct {
  const char* name;
  armloop_nn_cell cell;
  int32_t input_size;
  int32_t hidden_size;
  int32_t fc_size;
  int32_t output_size;
  const double* input_mean;
  const double* input_inv_std;
  const double* output_mean;
  const double* output_std;
  double input_scale;             /* s_x */
  const double* head_out_scale;   /* [output_size], s_fc * s_w_head[c] */
  const armloop_nn_lstm_s8_params* lstm;
  const armloop_nn_gru_s8_params* gru;
  armloop_nn_dense_s8_params fc;   /* s8 -> s8 (s_in = 1/128, s_out = s_fc) */
  armloop_nn_dense_s8_params head; /* s8 -> int32 accumulators */
} armloop_nn_rnn_s8_model;

/* Status of a network step. The step never fails on finite input; a
 * non-finite input gives ARMLOOP_NN_BAD_INPUT, leaves the state untouched
 * and writes zeros to the output. (Non-finite: any x_k, or the normalised
 * z_k = (x_k - mean_k) * inv_std_k overflowing double; the f32 step also
 * refuses |z_k| > FLT_MAX. head_acc, when given, is zeroed too.) */
typedef enum { ARMLOOP_NN_OK = 0, ARMLOOP_NN_BAD_INPUT = 1, ARMLOOP_NN_BAD_MODEL = 2 } armloop_nn_status;

/* Checks a model's shapes and pointers (set-up time; reads every parameter):
 * sizes in 1..ARMLOOP_NN_MAX_FEATURES and consistent, exactly one of
 * lstm / gru set and matching `cell`, every array non-NULL (the head's
 * multiplier / shift may be NULL), normalisation constants finite;
 * f32: every weight and bias finite; s8: input_scale finite and > 0,
 * head_out_scale finite, int8 weights in [-127, 127], multipliers 0 or in
 * [2^30, 2^31), shifts with 1 <= 31 - shift <= 62, and
 * |bias| <= 2^31 - 1 - in_features * 127 * 128 (no int32 accumulator can
 * overflow). A step on a model that does not validate is undefined. */
armloop_nn_status armloop_nn_rnn_f32_validate(const armloop_nn_rnn_f32_model* m);
size_t armloop_nn_rnn_f32_state_size(const armloop_nn_rnn_f32_model* m);
size_t armloop_nn_rnn_f32_buffer_size(const armloop_nn_rnn_f32_model* m);
void armloop_nn_rnn_f32_reset(const armloop_nn_rnn_f32_model* m, void* state);
/* x: [input_size] raw features; tau: [output_size] N m. */
armloop_nn_status armloop_nn_rnn_f32_step(const armloop_nn_rnn_f32_model* m, void* state, void* scratch,
                                          const double* x, double* tau);

armloop_nn_status armloop_nn_rnn_s8_validate(const armloop_nn_rnn_s8_model* m);
size_t armloop_nn_rnn_s8_state_size(const armloop_nn_rnn_s8_model* m);
size_t armloop_nn_rnn_s8_buffer_size(const armloop_nn_rnn_s8_model* m);
void armloop_nn_rnn_s8_reset(const armloop_nn_rnn_s8_model* m, void* state);
/* head_acc (may be NULL): [output_size] int32 accumulators of the head, the
 * bit-exact quantity the golden vectors check. */
armloop_nn_status armloop_nn_rnn_s8_step(const armloop_nn_rnn_s8_model* m, void* state, void* scratch,
                                         const double* x, double* tau, int32_t* head_acc);

/* Which vector path this build uses ("portable", "avx2", "avx512vnni"). */
const char* armloop_nn_kernel_path(void);

/* ---- IK seed network (issue 4; docs/ik.md, "Seed network") -------------- */
/* Feed-forward IK seed: target position (m) -> joint angles (rad). Internally
 * a chain of MLP stages (1 stage = single MLP; n stages = HNN) with input /
 * output normalisation. Stage s reads [x, y, z, q of its input_joints] (the
 * input joints come from earlier stages, in double), normalises them
 * (z = (v - input_mean) * input_inv_std, double), runs its layers (ReLU
 * after every layer but the last) and writes its output_joints as
 * q = y * output_std + output_mean (double), clamped to [q_lower, q_upper].
 * Joints no stage writes keep q_default (q7 of tsai7: it does not move the
 * end point). A non-finite target gives ARMLOOP_NN_BAD_INPUT and q_default.
 *
 * s8: per stage the normalised input is quantised to int16 (not int8: an
 * int8 target would be a ~6 mm grid), x_q = clamp(floor(z / s_x + 0.5),
 * -32768, 32767) in double; the first layer is int8 weights x int16 input
 * summed in int32 (acc = b_q + sum W_q x_q, bias at s_w[c] * s_x); every
 * other layer takes int8 input through the runtime's dense kernels. Hidden
 * layers requantise to their calibrated scale (docs/nn_runtime.md
 * requantize, sat8) then ReLU (max(0, y_q)); the last layer gives int32
 * accumulators and q = acc * out_scale * output_std + output_mean, left to
 * right in double. */

#define ARMLOOP_NN_IK_MAX_JOINTS 32

typedef struct {
  int32_t n_inputs;             /* 3 + number of input joints */
  int32_t n_outputs;            /* joints this stage writes */
  const int32_t* input_joints;  /* [n_inputs - 3] joint indices (NULL when n_inputs == 3) */
  const int32_t* output_joints; /* [n_outputs] joint indices */
  const double* input_mean;     /* [n_inputs] (m for x, y, z; rad for joints) */
  const double* input_inv_std;  /* [n_inputs] */
  const double* output_mean;    /* [n_outputs], rad */
  const double* output_std;     /* [n_outputs], rad */
  int32_t n_layers;             /* >= 1 */
  const armloop_nn_dense_f32_params* layers; /* [n_layers] */
} armloop_nn_ik_seed_f32_stage;

struct armloop_nn_ik_seed_f32_model {
  const char* name;
  uint16_t n_joints;
  uint16_t n_stages;
  const double* q_default; /* [n_joints], rad */
  const double* q_lower;   /* [n_joints], rad: outputs are clamped into the limits */
  const double* q_upper;   /* [n_joints], rad */
  const armloop_nn_ik_seed_f32_stage* stages; /* [n_stages] */
};
typedef struct armloop_nn_ik_seed_f32_model armloop_nn_ik_seed_f32_model;

typedef struct {
  int32_t n_inputs;
  int32_t n_outputs;
  const int32_t* input_joints;
  const int32_t* output_joints;
  const double* input_mean;
  const double* input_inv_std;
  const double* output_mean;
  const double* output_std;
  double input_scale;       /* s_x of the normalised stage input (int16 grid) */
  int32_t n_layers;         /* >= 1 */
  const armloop_nn_dense_s8_params* layers; /* layer 0 takes the int16 input; hidden layers requantise
                                                (+ ReLU); the last gives accumulators (mult/shift NULL) */
  const double* out_scale;  /* [n_outputs], s_in_last * s_w_last[c]: y = acc * out_scale */
} armloop_nn_ik_seed_s8_stage;

struct armloop_nn_ik_seed_s8_model {
  const char* name;
  uint16_t n_joints;
  uint16_t n_stages;
  const double* q_default;
  const double* q_lower;
  const double* q_upper;
  const armloop_nn_ik_seed_s8_stage* stages;
};
typedef struct armloop_nn_ik_seed_s8_model armloop_nn_ik_seed_s8_model;

/* validate: set-up time, reads every parameter (shapes chain, joint indices
 * in range, input joints written by an earlier stage, no joint written
 * twice, n_joints in 1..ARMLOOP_NN_IK_MAX_JOINTS, everything finite,
 * q_lower <= q_upper; s8 as armloop_nn_rnn_s8_validate for the layers).
 * run: real-time safe (no allocation, no system call); the model must
 * validate; scratch of *_buffer_size() bytes, 64-byte aligned. */
armloop_nn_status armloop_nn_ik_seed_f32_validate(const armloop_nn_ik_seed_f32_model* m);
size_t armloop_nn_ik_seed_f32_buffer_size(const armloop_nn_ik_seed_f32_model* m);
armloop_nn_status armloop_nn_ik_seed_f32_run(const armloop_nn_ik_seed_f32_model* m, void* scratch,
                                             const float target_m[3], float* q_rad /* n_joints */);

armloop_nn_status armloop_nn_ik_seed_s8_validate(const armloop_nn_ik_seed_s8_model* m);
size_t armloop_nn_ik_seed_s8_buffer_size(const armloop_nn_ik_seed_s8_model* m);
armloop_nn_status armloop_nn_ik_seed_s8_run(const armloop_nn_ik_seed_s8_model* m, void* scratch,
                                            const float target_m[3], float* q_rad /* n_joints */);
/* The same, also giving every stage's last-layer int32 accumulators, stage
 * after stage ([sum of n_outputs]; the bit-exact quantity the golden vectors
 * check; zeros on bad input). */
armloop_nn_status armloop_nn_ik_seed_s8_run_acc(const armloop_nn_ik_seed_s8_model* m, void* scratch,
                                                const float target_m[3], float* q_rad, int32_t* last_acc);

#ifdef __cplusplus
}
#endif

#endif /* ARMLOOP_NN_H */
