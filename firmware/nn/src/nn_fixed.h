/* Integer primitives of docs/nn_runtime.md ("Integer primitives"), inline.
 *
 * Internal to firmware/nn (the tests include it too, so it is valid C99 and
 * C++ and clean under -Wconversion). Every shift is arithmetic; the runtime
 * refuses to compile where `>>` of a negative signed value is not (below).
 */
#ifndef ARMLOOP_NN_FIXED_H
#define ARMLOOP_NN_FIXED_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* `>>` of a negative signed integer is implementation-defined in C99; the
 * arithmetic needs it arithmetic (gcc, clang, arm-none-eabi-gcc). A compiler
 * that shifts logically fails here: the array size is -1. */
typedef char armloop_nn_check_arithmetic_shift32[(((int32_t)-1 >> 1) == -1 && ((int32_t)-5 >> 1) == -3) ? 1 : -1];
typedef char armloop_nn_check_arithmetic_shift64[(((int64_t)-1 >> 1) == -1 && ((int64_t)-5 >> 1) == -3) ? 1 : -1];

#define ARMLOOP_NN_Q11_ONE 2048
#define ARMLOOP_NN_Q15_ONE 32768

/* (v + (1 << (r - 1))) >> r, r >= 1: round half up. int32 form. */
static inline int32_t armloop_nn_rshift_round32(int32_t v, int r) {
  return (int32_t)((v + ((int32_t)1 << (r - 1))) >> r);
}

/* The same in int64 (requantisation). */
static inline int64_t armloop_nn_rshift_round64(int64_t v, int r) {
  return (v + ((int64_t)1 << (r - 1))) >> r;
}

/* rshift_round((int64) acc * mult, 31 - shift), not saturated. The model is
 * validated so that 1 <= 31 - shift <= 62 and mult is in [2^30, 2^31) or 0;
 * |acc * mult| < 2^62, so the sum with the rounding term cannot overflow. */
static inline int64_t armloop_nn_requantize(int32_t acc, int32_t mult, int32_t shift) {
  return armloop_nn_rshift_round64((int64_t)acc * (int64_t)mult, (int)(31 - shift));
}

static inline int8_t armloop_nn_sat8(int64_t v) {
  return (int8_t)(v < -128 ? -128 : (v > 127 ? 127 : v));
}

static inline int16_t armloop_nn_sat16(int64_t v) {
  return (int16_t)(v < -32768 ? -32768 : (v > 32767 ? 32767 : v));
}

static inline int32_t armloop_nn_clamp32(int64_t v, int32_t lo, int32_t hi) {
  return (int32_t)(v < lo ? lo : (v > hi ? hi : v));
}

#ifdef __cplusplus
}
#endif

#endif /* ARMLOOP_NN_FIXED_H */
