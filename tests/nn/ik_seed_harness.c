/* Test harness of the IK seed runtime against the exporter's headers
 * (tests/python/test_ik_seed_export.py compiles and runs it).
 *
 * Build (pytest does this):
 *   gcc -std=c99 -O2 -Wall -Wextra -Wpedantic -Werror -I firmware/nn/include -I DIR
 *       firmware/nn/src/\*.c tests/nn/ik_seed_harness.c -lm
 *       -DSEED_HEADER='"<name>_<prec>.h"' -DSEED_VECTORS='"<name>_<prec>_vectors.h"'
 *       -DSEED_PREFIX=<name>_<prec> -DSEED_S8=1|0
 *
 * Modes (argv[1]):
 *   vectors   the fixed targets of SEED_VECTORS
 *   stdin     targets from stdin, 3 numbers per line ("nan" allowed)
 *   bench N   N runs over the vector targets, 7 rounds; prints "ns_per_run <median round>" and
 *             "ns_per_run_min <fastest round>" (on a loaded host the fastest is the honest one)
 * Output of vectors/stdin: "validate <status>", "size <scratch bytes>", then per target
 *   "<i> <status> <q...>" (s8: then "<acc...>"), floats printed with %.9g.
 */
#define _POSIX_C_SOURCE 199309L /* clock_gettime */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "armloop_nn/armloop_nn.h"

#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)

#include SEED_HEADER
#include SEED_VECTORS
#define MODEL CAT(SEED_PREFIX, _model)
#define VEC(s) CAT(CAT(SEED_PREFIX, _vectors_), s)
#define N_TARGETS ((int)(sizeof VEC(target) / sizeof VEC(target)[0]))

#define MAX_J 32
#define MAX_ACC 64

static unsigned char scratch_mem[1 << 16] __attribute__((aligned(64)));

static armloop_nn_status run_one(const float t[3], float* q, int32_t* acc) {
#if SEED_S8
  return armloop_nn_ik_seed_s8_run_acc(&MODEL, scratch_mem, t, q, acc);
#else
  (void)acc;
  return armloop_nn_ik_seed_f32_run(&MODEL, scratch_mem, t, q);
#endif
}

static size_t n_acc(void) {
  size_t n = 0;
  uint16_t s;
  for (s = 0; s < MODEL.n_stages; ++s) n += (size_t)MODEL.stages[s].n_outputs;
  return n;
}

static void print_row(int i, armloop_nn_status st, const float* q, const int32_t* acc) {
  int j;
  size_t k;
  printf("%d %d", i, (int)st);
  for (j = 0; j < MODEL.n_joints; ++j) printf(" %.9g", (double)q[j]);
#if SEED_S8
  for (k = 0; k < n_acc(); ++k) printf(" %ld", (long)acc[k]);
#else
  (void)k;
  (void)acc;
#endif
  printf("\n");
}

static double now_ns(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

static int cmp_d(const void* a, const void* b) {
  const double x = *(const double*)a, y = *(const double*)b;
  return x < y ? -1 : (x > y ? 1 : 0);
}

int main(int argc, char** argv) {
  float q[MAX_J];
  int32_t acc[MAX_ACC];
  const char* mode = argc > 1 ? argv[1] : "vectors";
  size_t size;
  int i;
#if SEED_S8
  const armloop_nn_status v = armloop_nn_ik_seed_s8_validate(&MODEL);
  size = armloop_nn_ik_seed_s8_buffer_size(&MODEL);
#else
  const armloop_nn_status v = armloop_nn_ik_seed_f32_validate(&MODEL);
  size = armloop_nn_ik_seed_f32_buffer_size(&MODEL);
#endif
  if (MODEL.n_joints > MAX_J || n_acc() > MAX_ACC || size > sizeof scratch_mem) {
    fprintf(stderr, "model too large for the harness\n");
    return 2;
  }
  printf("validate %d\nsize %lu\npath %s\n", (int)v, (unsigned long)size, armloop_nn_kernel_path());
  if (v != ARMLOOP_NN_OK) return 0;
  if (strcmp(mode, "vectors") == 0) {
    for (i = 0; i < N_TARGETS; ++i) {
      const armloop_nn_status st = run_one(VEC(target)[i], q, acc);
      print_row(i, st, q, acc);
    }
  } else if (strcmp(mode, "stdin") == 0) {
    char line[512];
    i = 0;
    while (fgets(line, sizeof line, stdin) != NULL) {
      float t[3];
      char* p = line;
      char* end;
      int k;
      for (k = 0; k < 3; ++k) {
        t[k] = strtof(p, &end);
        if (end == p) {
          fprintf(stderr, "bad line %d\n", i);
          return 2;
        }
        p = end;
      }
      print_row(i++, run_one(t, q, acc), q, acc);
    }
  } else if (strcmp(mode, "bench") == 0) {
    const long n = argc > 2 ? atol(argv[2]) : 100000;
    double rounds[7];
    volatile float sink = 0.0f;
    int r;
    for (r = 0; r < 7; ++r) {
      long k;
      const double t0 = now_ns();
      for (k = 0; k < n; ++k) {
        run_one(VEC(target)[k % N_TARGETS], q, acc);
        sink += q[0];
      }
      rounds[r] = (now_ns() - t0) / (double)n;
    }
    qsort(rounds, 7, sizeof rounds[0], cmp_d);
    printf("ns_per_run %.1f\nns_per_run_min %.1f\n", rounds[3], rounds[0]); /* min: least disturbed round */
    (void)sink;
  } else {
    fprintf(stderr, "unknown mode %s\n", mode);
    return 2;
  }
  return 0;
}
