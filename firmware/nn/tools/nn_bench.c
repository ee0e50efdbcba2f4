/* armloop_nn_bench: step time of the paper-size networks in the C runtime.
 *
 * Builds LSTM-200 and GRU-200 (input 6, fc 50, head 2) parameter sets,
 * float32 and int8, filled with deterministic pseudo-random values (the
 * step time does not depend on them), runs `--steps` (default 20000) steps
 * of each after a warm-up, each step timed with CLOCK_MONOTONIC (the ~20 ns
 * of clock_gettime is inside every sample), and prints JSON:
 *   {"kernel_path": ..., "networks": {"lstm": {"f32": {"p50_ns": ..., "p99_ns": ...,
 *    "max_ns": ..., "min_ns": ..., "mean_ns": ...}, "s8": {...}}, "gru": {...}}}
 * Linked against armloop_nn (armloop_nn_bench) or the ARMLOOP_NN_PORTABLE
 * twin (armloop_nn_bench_portable). A report, never a test.
 */
#define _POSIX_C_SOURCE 199309L

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "armloop_nn/armloop_nn.h"

#define IN 6
#define HID 200
#define FC 50
#define OUT 2
#define G4 (4 * HID)
#define G3 (3 * HID)

static uint64_t rng_state = 0x9E3779B97F4A7C15ull;

static uint32_t rng(void) { /* xorshift64* */
  rng_state ^= rng_state >> 12;
  rng_state ^= rng_state << 25;
  rng_state ^= rng_state >> 27;
  return (uint32_t)((rng_state * 2685821657736338717ull) >> 32);
}

static float frand(float a) { return a * ((float)rng() / 2147483648.0f - 1.0f); }
static int8_t qrand(void) { return (int8_t)((int32_t)(rng() % 255u) - 127); }

static void fill_f(float* v, size_t n, float a) {
  size_t i;
  for (i = 0; i < n; ++i) v[i] = frand(a);
}
static void fill_q(int8_t* v, size_t n) {
  size_t i;
  for (i = 0; i < n; ++i) v[i] = qrand();
}
/* bias small, multiplier in [2^30, 2^31), shift as given */
static void fill_rq(int32_t* bias, int32_t* mult, int32_t* shift, size_t n, int32_t sh) {
  size_t i;
  for (i = 0; i < n; ++i) {
    if (bias != NULL) bias[i] = (int32_t)(rng() % 20001u) - 10000;
    mult[i] = (int32_t)((1u << 30) + (rng() >> 2));
    shift[i] = sh;
  }
}

/* float32 parameters */
static float f_wih[G4 * IN], f_whh[G4 * HID], f_b[G4], f_bih[G3], f_bhh[G3];
static float f_fcw[FC * HID], f_fcb[FC], f_hw[OUT * FC], f_hb[OUT];
/* int8 parameters */
static int8_t q_wih[G4 * IN], q_whh[G4 * HID], q_fcw[FC * HID], q_hw[OUT * FC];
static int32_t q_b[G4], q_bhh[G4], q_ihm[G4], q_ihs[G4], q_hhm[G4], q_hhs[G4];
static int32_t q_fcb[FC], q_fcm[FC], q_fcs[FC], q_hb[OUT];
static double in_mean[IN], in_inv_std[IN], out_mean[OUT], out_std[OUT], head_scale[OUT];

/* state and scratch, 64-byte aligned */
static union {
  double align;
  unsigned char b[8192];
} state_buf __attribute__((aligned(64)));
static union {
  double align;
  unsigned char b[65536];
} scratch_buf __attribute__((aligned(64)));

static double now_ns(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec * 1e9 + (double)t.tv_nsec;
}

static int cmp_double(const void* a, const void* b) {
  const double x = *(const double*)a, y = *(const double*)b;
  return (x > y) - (x < y);
}

typedef struct {
  double min, p50, p99, max, mean;
} stats;

static stats summarise(double* s, int n) {
  stats r;
  double sum = 0.0;
  int i;
  qsort(s, (size_t)n, sizeof(double), cmp_double);
  for (i = 0; i < n; ++i) sum += s[i];
  r.min = s[0];
  r.p50 = s[n / 2];
  r.p99 = s[(int)((long)n * 99 / 100)];
  r.max = s[n - 1];
  r.mean = sum / n;
  return r;
}

static void features(int t, double* x) {
  const double w = 2.0 * 3.14159265358979323846 * 0.5e-3 * t;
  x[0] = 0.8 * sin(w);
  x[1] = 0.5 * cos(1.3 * w);
  x[2] = 2.0 * cos(w);
  x[3] = -1.5 * sin(1.3 * w);
  x[4] = -3.0 * sin(w);
  x[5] = -2.0 * cos(1.3 * w);
}

static stats run_f32(const armloop_nn_rnn_f32_model* m, int steps, int warmup, double* samples) {
  double x[IN], tau[OUT];
  int t;
  volatile double sink = 0.0;
  armloop_nn_rnn_f32_reset(m, state_buf.b);
  for (t = -warmup; t < steps; ++t) {
    double t0, t1;
    features(t, x);
    t0 = now_ns();
    (void)armloop_nn_rnn_f32_step(m, state_buf.b, scratch_buf.b, x, tau);
    t1 = now_ns();
    sink += tau[0];
    if (t >= 0) samples[t] = t1 - t0;
  }
  (void)sink;
  return summarise(samples, steps);
}

static stats run_s8(const armloop_nn_rnn_s8_model* m, int steps, int warmup, double* samples) {
  double x[IN], tau[OUT];
  int32_t acc[OUT];
  int t;
  volatile double sink = 0.0;
  armloop_nn_rnn_s8_reset(m, state_buf.b);
  for (t = -warmup; t < steps; ++t) {
    double t0, t1;
    features(t, x);
    t0 = now_ns();
    (void)armloop_nn_rnn_s8_step(m, state_buf.b, scratch_buf.b, x, tau, acc);
    t1 = now_ns();
    sink += tau[0];
    if (t >= 0) samples[t] = t1 - t0;
  }
  (void)sink;
  return summarise(samples, steps);
}

static void print_stats(const char* name, stats s, int last) {
  printf("      \"%s\": {\"p50_ns\": %.0f, \"p99_ns\": %.0f, \"max_ns\": %.0f, \"min_ns\": %.0f, \"mean_ns\": %.1f}%s\n",
         name, s.p50, s.p99, s.max, s.min, s.mean, last ? "" : ",");
}

int main(int argc, char** argv) {
  int steps = 20000, warmup = 2000, i;
  double* samples;
  stats ls_f, ls_q, gr_f, gr_q;
  armloop_nn_lstm_f32_params lf = {IN, HID, f_wih, f_whh, f_b};
  armloop_nn_gru_f32_params gf = {IN, HID, f_wih, f_whh, f_bih, f_bhh};
  armloop_nn_lstm_s8_params lq = {IN, HID, q_wih, q_whh, q_b, q_ihm, q_ihs, q_hhm, q_hhs};
  armloop_nn_gru_s8_params gq = {IN, HID, q_wih, q_whh, q_b, q_bhh, q_ihm, q_ihs, q_hhm, q_hhs};
  armloop_nn_rnn_f32_model mf;
  armloop_nn_rnn_s8_model mq;

  for (i = 1; i < argc; ++i) {
    if (strcmp(argv[i], "--steps") == 0 && i + 1 < argc) {
      steps = atoi(argv[++i]);
    } else {
      fprintf(stderr, "usage: %s [--steps N]\n", argv[0]);
      return 2;
    }
  }
  if (steps < 1) steps = 1;

  fill_f(f_wih, sizeof f_wih / sizeof f_wih[0], 0.4f);
  fill_f(f_whh, sizeof f_whh / sizeof f_whh[0], 0.07f);
  fill_f(f_b, G4, 0.1f);
  fill_f(f_bih, G3, 0.1f);
  fill_f(f_bhh, G3, 0.1f);
  fill_f(f_fcw, sizeof f_fcw / sizeof f_fcw[0], 0.07f);
  fill_f(f_fcb, FC, 0.1f);
  fill_f(f_hw, sizeof f_hw / sizeof f_hw[0], 0.14f);
  fill_f(f_hb, OUT, 0.1f);
  fill_q(q_wih, sizeof q_wih);
  fill_q(q_whh, sizeof q_whh);
  fill_q(q_fcw, sizeof q_fcw);
  fill_q(q_hw, sizeof q_hw);
  /* shifts chosen so the Q4.11 gate values land inside +-16 (realistic ranges) */
  fill_rq(q_b, q_ihm, q_ihs, G4, -7);
  fill_rq(q_bhh, q_hhm, q_hhs, G4, -10);
  fill_rq(q_fcb, q_fcm, q_fcs, FC, -12);
  for (i = 0; i < OUT; ++i) q_hb[i] = (int32_t)(rng() % 2001u) - 1000;
  for (i = 0; i < IN; ++i) {
    in_mean[i] = 0.01 * i;
    in_inv_std[i] = 1.0 / (1.0 + 0.1 * i);
  }
  for (i = 0; i < OUT; ++i) {
    out_mean[i] = 0.5 * i;
    out_std[i] = 20.0 + i;
    head_scale[i] = 1e-4;
  }

  memset(&mf, 0, sizeof mf);
  mf.name = "bench";
  mf.input_size = IN;
  mf.hidden_size = HID;
  mf.fc_size = FC;
  mf.output_size = OUT;
  mf.input_mean = in_mean;
  mf.input_inv_std = in_inv_std;
  mf.output_mean = out_mean;
  mf.output_std = out_std;
  mf.fc.in_features = HID;
  mf.fc.out_features = FC;
  mf.fc.weight = f_fcw;
  mf.fc.bias = f_fcb;
  mf.head.in_features = FC;
  mf.head.out_features = OUT;
  mf.head.weight = f_hw;
  mf.head.bias = f_hb;

  memset(&mq, 0, sizeof mq);
  mq.name = "bench";
  mq.input_size = IN;
  mq.hidden_size = HID;
  mq.fc_size = FC;
  mq.output_size = OUT;
  mq.input_mean = in_mean;
  mq.input_inv_std = in_inv_std;
  mq.output_mean = out_mean;
  mq.output_std = out_std;
  mq.input_scale = 4.0 / 127.0;
  mq.head_out_scale = head_scale;
  mq.fc.in_features = HID;
  mq.fc.out_features = FC;
  mq.fc.weight = q_fcw;
  mq.fc.bias = q_fcb;
  mq.fc.multiplier = q_fcm;
  mq.fc.shift = q_fcs;
  mq.head.in_features = FC;
  mq.head.out_features = OUT;
  mq.head.weight = q_hw;
  mq.head.bias = q_hb;

  samples = (double*)malloc(sizeof(double) * (size_t)steps);
  if (samples == NULL) return 1;

  mf.cell = ARMLOOP_NN_CELL_LSTM;
  mf.lstm = &lf;
  mq.cell = ARMLOOP_NN_CELL_LSTM;
  mq.lstm = &lq;
  if (armloop_nn_rnn_f32_validate(&mf) != ARMLOOP_NN_OK || armloop_nn_rnn_s8_validate(&mq) != ARMLOOP_NN_OK ||
      armloop_nn_rnn_f32_state_size(&mf) > sizeof state_buf || armloop_nn_rnn_f32_buffer_size(&mf) > sizeof scratch_buf ||
      armloop_nn_rnn_s8_state_size(&mq) > sizeof state_buf || armloop_nn_rnn_s8_buffer_size(&mq) > sizeof scratch_buf) {
    fprintf(stderr, "bench LSTM model invalid\n");
    return 1;
  }
  ls_f = run_f32(&mf, steps, warmup, samples);
  ls_q = run_s8(&mq, steps, warmup, samples);

  mf.cell = ARMLOOP_NN_CELL_GRU;
  mf.lstm = NULL;
  mf.gru = &gf;
  mq.cell = ARMLOOP_NN_CELL_GRU;
  mq.lstm = NULL;
  mq.gru = &gq;
  if (armloop_nn_rnn_f32_validate(&mf) != ARMLOOP_NN_OK || armloop_nn_rnn_s8_validate(&mq) != ARMLOOP_NN_OK ||
      armloop_nn_rnn_f32_buffer_size(&mf) > sizeof scratch_buf || armloop_nn_rnn_s8_buffer_size(&mq) > sizeof scratch_buf) {
    fprintf(stderr, "bench GRU model invalid\n");
    return 1;
  }
  gr_f = run_f32(&mf, steps, warmup, samples);
  gr_q = run_s8(&mq, steps, warmup, samples);
  free(samples);

  printf("{\n  \"kernel_path\": \"%s\",\n", armloop_nn_kernel_path());
  printf("  \"shape\": {\"input\": %d, \"hidden\": %d, \"fc\": %d, \"output\": %d},\n", IN, HID, FC, OUT);
  printf("  \"steps\": %d,\n  \"warmup\": %d,\n  \"clock\": \"CLOCK_MONOTONIC\",\n", steps, warmup);
  printf("  \"networks\": {\n    \"lstm\": {\n");
  print_stats("f32", ls_f, 0);
  print_stats("s8", ls_q, 1);
  printf("    },\n    \"gru\": {\n");
  print_stats("f32", gr_f, 0);
  print_stats("s8", gr_q, 1);
  printf("    }\n  }\n}\n");
  return 0;
}
