/* Test harness of the NN runtime against the exporter's headers
 * (tests/python/test_nn_export.py compiles and runs it).
 *
 * Build (pytest does this):
 *   gcc -std=c99 -O2 -Wall -Wextra -Werror -I firmware/nn/include -I firmware/nn/src -I DIR
 *       firmware/nn/src/\*.c tests/nn/nn_harness.c -lm
 *       -DMODEL_HEADER='"<name>_<prec>.h"' -DVECTORS_HEADER='"<name>_<prec>_vectors.h"'
 *       -DNN_PREFIX=<name>_<prec> -DNN_S8=1|0
 * Without MODEL_HEADER only the `act` mode is built.
 *
 * Modes (argv[1]):
 *   act      every int16 input v: "v sigmoid_q15(v) tanh_q15(v)"
 *   vectors  the golden input sequence of VECTORS_HEADER, state reset first and carried
 *   stdin    raw feature rows from stdin (input_size doubles per line, "nan" allowed),
 *            state reset first and carried
 * Output of vectors/stdin: a header "path <kernel path>", "validate <status>",
 * "sizes <state> <buffer>", then one line per step:
 *   s8:  "<step> <status> <head_acc...> <tau...>"   f32: "<step> <status> <tau...>"
 * (doubles printed with %.17g, so they parse back exactly).
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "armloop_nn/armloop_nn.h"

#define NN_CAT_(a, b) a##b
#define NN_CAT(a, b) NN_CAT_(a, b)

#ifdef MODEL_HEADER
#include MODEL_HEADER
#define NN_MODEL NN_CAT(NN_PREFIX, _model)
#ifndef NN_S8
#error "define NN_S8 (1: s8 model, 0: f32 model)"
#endif
#endif

#ifdef VECTORS_HEADER
#include VECTORS_HEADER
#define NN_VEC(s) NN_CAT(NN_CAT(NN_PREFIX, _vectors_), s)
#endif

static int mode_act(void) {
  int32_t v;
  for (v = -32768; v <= 32767; ++v) {
    printf("%d %d %d\n", (int)v, (int)armloop_nn_sigmoid_q15((int16_t)v), (int)armloop_nn_tanh_q15((int16_t)v));
  }
  return 0;
}

#ifdef MODEL_HEADER

#define MAX_IO 64

typedef struct {
  void* raw_state;
  void* raw_scratch;
  void* state;
  void* scratch;
} harness_buffers;

/* 64-byte aligned block, pre-filled with garbage: reset must clear the state and the
 * step must write scratch before reading it. */
static void* alloc_aligned(size_t n, void** raw) {
  uintptr_t p;
  *raw = malloc(n + ARMLOOP_NN_ALIGNMENT);
  if (*raw == NULL) {
    fprintf(stderr, "out of memory\n");
    exit(2);
  }
  memset(*raw, 0xA5, n + ARMLOOP_NN_ALIGNMENT);
  p = ((uintptr_t)*raw + (ARMLOOP_NN_ALIGNMENT - 1)) & ~(uintptr_t)(ARMLOOP_NN_ALIGNMENT - 1);
  return (void*)p;
}

static int setup(harness_buffers* b) {
  int status;
  size_t ss, bs;
#if NN_S8
  status = (int)armloop_nn_rnn_s8_validate(&NN_MODEL);
  ss = armloop_nn_rnn_s8_state_size(&NN_MODEL);
  bs = armloop_nn_rnn_s8_buffer_size(&NN_MODEL);
#else
  status = (int)armloop_nn_rnn_f32_validate(&NN_MODEL);
  ss = armloop_nn_rnn_f32_state_size(&NN_MODEL);
  bs = armloop_nn_rnn_f32_buffer_size(&NN_MODEL);
#endif
  printf("path %s\n", armloop_nn_kernel_path());
  printf("validate %d\n", status);
  printf("sizes %lu %lu\n", (unsigned long)ss, (unsigned long)bs);
  if (NN_MODEL.input_size > MAX_IO || NN_MODEL.output_size > MAX_IO) {
    fprintf(stderr, "model io too wide for the harness\n");
    return 1;
  }
  b->state = alloc_aligned(ss, &b->raw_state);
  b->scratch = alloc_aligned(bs, &b->raw_scratch);
#if NN_S8
  armloop_nn_rnn_s8_reset(&NN_MODEL, b->state);
#else
  armloop_nn_rnn_f32_reset(&NN_MODEL, b->state);
#endif
  return status;
}

static void step(harness_buffers* b, long k, const double* x) {
  double tau[MAX_IO];
  int j, status;
#if NN_S8
  int32_t acc[MAX_IO];
  for (j = 0; j < NN_MODEL.output_size; ++j) acc[j] = 0x5A5A5A5A;
  status = (int)armloop_nn_rnn_s8_step(&NN_MODEL, b->state, b->scratch, x, tau, acc);
  printf("%ld %d", k, status);
  for (j = 0; j < NN_MODEL.output_size; ++j) printf(" %ld", (long)acc[j]);
#else
  status = (int)armloop_nn_rnn_f32_step(&NN_MODEL, b->state, b->scratch, x, tau);
  printf("%ld %d", k, status);
#endif
  for (j = 0; j < NN_MODEL.output_size; ++j) printf(" %.17g", tau[j]);
  printf("\n");
}

static void release(harness_buffers* b) {
  free(b->raw_state);
  free(b->raw_scratch);
}

#ifdef VECTORS_HEADER
static int mode_vectors(void) {
  harness_buffers b;
  long k;
  const long steps = (long)(sizeof(NN_VEC(input)) / sizeof(NN_VEC(input)[0]));
  if ((long)(sizeof(NN_VEC(input)[0]) / sizeof(double)) != (long)NN_MODEL.input_size) {
    fprintf(stderr, "vectors and model disagree on the input size\n");
    return 1;
  }
  if (setup(&b) != 0) return 1;
  for (k = 0; k < steps; ++k) step(&b, k, NN_VEC(input)[k]);
  release(&b);
  return 0;
}
#endif

static int mode_stdin(void) {
  harness_buffers b;
  double x[MAX_IO];
  long k = 0;
  int j, n = (int)NN_MODEL.input_size;
  if (setup(&b) != 0) return 1;
  for (;;) {
    for (j = 0; j < n; ++j) {
      char tok[128];
      if (scanf("%127s", tok) != 1) {
        if (j != 0) fprintf(stderr, "truncated input row\n");
        release(&b);
        return j != 0;
      }
      x[j] = strtod(tok, NULL);
    }
    step(&b, k++, x);
  }
}
#endif /* MODEL_HEADER */

int main(int argc, char** argv) {
  const char* mode = argc > 1 ? argv[1] : "vectors";
  if (strcmp(mode, "act") == 0) return mode_act();
#ifdef MODEL_HEADER
#ifdef VECTORS_HEADER
  if (strcmp(mode, "vectors") == 0) return mode_vectors();
#endif
  if (strcmp(mode, "stdin") == 0) return mode_stdin();
#endif
  fprintf(stderr, "unknown or unavailable mode %s\n", mode);
  return 2;
}
