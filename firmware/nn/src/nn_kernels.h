/* The hot primitives behind the layer kernels, one table per code path.
 *
 * Internal to firmware/nn. The portable table is the reference; the vector
 * tables exist only where the compiler targets their instruction sets (and
 * ARMLOOP_NN_PORTABLE is not defined), and give the same integers as the
 * portable one (int32 sums are exact in any order; float results may differ
 * in the last bits: summation order, FMA, vector exp/tanh).
 *
 * The public kernels use ARMLOOP_NN_DEFAULT_KERNELS, chosen at compile time;
 * the *_with() entry points take a table, so a test can run one build's
 * every path side by side (armloop_nn_kernel_variants).
 */
#ifndef ARMLOOP_NN_KERNELS_H
#define ARMLOOP_NN_KERNELS_H

#include <stddef.h>
#include <stdint.h>

#include "armloop_nn/armloop_nn.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct armloop_nn_kernels {
  const char* name; /* "portable", "avx2", "avx512vnni" */

  /* y[r] = add[r] + sum_k w[r * cols + k] * x[k] for r < rows (add == NULL: 0).
   * w row-major, no alignment required; add may alias y, x must not. */
  void (*mv_f32)(const float* w, int32_t rows, int32_t cols, const float* x, const float* add, float* y);
  /* The same in integers: int8 x int8 products summed in int32. */
  void (*mv_s8)(const int8_t* w, int32_t rows, int32_t cols, const int8_t* x, const int32_t* add, int32_t* y);

  /* out[i] = 1 / (1 + exp(-in[i])), out[i] = tanh(in[i]); in may alias out. */
  void (*sigmoid_f32)(const float* in, float* out, int32_t n);
  void (*tanh_f32)(const float* in, float* out, int32_t n);

  /* out[i] = sigmoid_q15(in[i]) / tanh_q15(in[i]) (the table interpolation); in may alias out. */
  void (*sigmoid_q15)(const int16_t* in, int16_t* out, int32_t n);
  void (*tanh_q15)(const int16_t* in, int16_t* out, int32_t n);

  /* out[i] = sat16(requantize(a[i], am[i], as[i]) + requantize(b[i], bm[i], bs[i])),
   * the sum in int64 (LSTM gates, GRU r and z). */
  void (*requant2_sat16)(const int32_t* a, const int32_t* am, const int32_t* as, const int32_t* b,
                         const int32_t* bm, const int32_t* bs, int16_t* out, int32_t n);

  /* The GRU's n pre-activation: out[i] = sat16(requantize(a[i], am[i], as[i]) +
   * rshift_round(r[i] * sat16(requantize(b[i], bm[i], bs[i])), 15)), the
   * first term not saturated before the sum (int64). */
  void (*gru_n_sat16)(const int32_t* a, const int32_t* am, const int32_t* as, const int32_t* b, const int32_t* bm,
                      const int32_t* bs, const int16_t* r, int16_t* out, int32_t n);
} armloop_nn_kernels;

extern const armloop_nn_kernels armloop_nn_kernels_portable;
/* Portable entries, for vector tables that have none of their own. */
void armloop_nn_requant2_sat16_portable(const int32_t* a, const int32_t* am, const int32_t* as, const int32_t* b,
                                        const int32_t* bm, const int32_t* bs, int16_t* out, int32_t n);
void armloop_nn_gru_n_sat16_portable(const int32_t* a, const int32_t* am, const int32_t* as, const int32_t* b,
                                     const int32_t* bm, const int32_t* bs, const int16_t* r, int16_t* out, int32_t n);

/* Every table compiled into this build, portable first, NULL-terminated. */
extern const armloop_nn_kernels* const armloop_nn_kernel_variants[];

/* ---- layer steps on an explicit table (the public kernels call these) --- */
void armloop_nn_dense_f32_with(const armloop_nn_kernels* k, const armloop_nn_dense_f32_params* p, const float* in,
                               float* out);
void armloop_nn_dense_s8_with(const armloop_nn_kernels* k, const armloop_nn_dense_s8_params* p, const int8_t* in,
                              int8_t* out);
void armloop_nn_dense_s8_s32_with(const armloop_nn_kernels* k, const armloop_nn_dense_s8_params* p,
                                  const int8_t* in, int32_t* out);
void armloop_nn_lstm_step_f32_with(const armloop_nn_kernels* k, const armloop_nn_lstm_f32_params* p, const float* x,
                                   float* h, float* c, void* scratch);
void armloop_nn_lstm_step_s8_with(const armloop_nn_kernels* k, const armloop_nn_lstm_s8_params* p,
                                  const int8_t* x, int8_t* h_q, int16_t* c_q11, void* scratch);
void armloop_nn_gru_step_f32_with(const armloop_nn_kernels* k, const armloop_nn_gru_f32_params* p, const float* x,
                                  float* h, void* scratch);
void armloop_nn_gru_step_s8_with(const armloop_nn_kernels* k, const armloop_nn_gru_s8_params* p, const int8_t* x,
                                 int16_t* h_q15, void* scratch);
armloop_nn_status armloop_nn_rnn_f32_step_with(const armloop_nn_kernels* k, const armloop_nn_rnn_f32_model* m,
                                               void* state, void* scratch, const double* x, double* tau);
armloop_nn_status armloop_nn_rnn_s8_step_with(const armloop_nn_kernels* k, const armloop_nn_rnn_s8_model* m,
                                              void* state, void* scratch, const double* x, double* tau,
                                              int32_t* head_acc);

/* Bytes rounded up to the alignment every sub-buffer keeps. */
#define ARMLOOP_NN_ALIGN_UP(n) ((((size_t)(n)) + (ARMLOOP_NN_ALIGNMENT - 1)) & ~(size_t)(ARMLOOP_NN_ALIGNMENT - 1))

/* ---- which paths this translation unit's compiler targets -------------- */
#if !defined(ARMLOOP_NN_PORTABLE) && defined(__AVX512F__) && defined(__AVX512BW__) && defined(__AVX512VNNI__)
#define ARMLOOP_NN_HAVE_AVX512VNNI 1
#endif
#if !defined(ARMLOOP_NN_PORTABLE) && defined(__AVX2__) && defined(__FMA__)
#define ARMLOOP_NN_HAVE_AVX2 1
#endif

#ifdef ARMLOOP_NN_HAVE_AVX512VNNI
extern const armloop_nn_kernels armloop_nn_kernels_avx512vnni;
#endif
#ifdef ARMLOOP_NN_HAVE_AVX2
extern const armloop_nn_kernels armloop_nn_kernels_avx2;
#endif

/* The library's own choice (its sources all build with the same flags). */
#if defined(ARMLOOP_NN_HAVE_AVX512VNNI)
#define ARMLOOP_NN_DEFAULT_KERNELS (&armloop_nn_kernels_avx512vnni)
#elif defined(ARMLOOP_NN_HAVE_AVX2)
#define ARMLOOP_NN_DEFAULT_KERNELS (&armloop_nn_kernels_avx2)
#else
#define ARMLOOP_NN_DEFAULT_KERNELS (&armloop_nn_kernels_portable)
#endif

#ifdef __cplusplus
}
#endif

#endif /* ARMLOOP_NN_KERNELS_H */
