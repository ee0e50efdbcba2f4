// The IK seed runtime (firmware/nn/src/ik_seed.c): validation refuses every
// malformed model it promises to, a run never allocates, outputs respect the
// limits and q_default, and a bad target is reported. The numerical agreement
// with torch and the integer reference is tests/python/test_ik_seed_export.py
// (through the exported headers); here the models are small hand-made ones.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "armloop_nn/armloop_nn.h"
#include "malloc_guard.hpp"

namespace {

constexpr int kJoints = 4;

// Two stages: stage 0 writes joints 0, 1 from (x, y, z); stage 1 writes joint 2
// from (x, y, z, q0, q1). Joint 3 keeps q_default. Hidden width 5.
struct F32Model {
  std::vector<float> w0a = std::vector<float>(5 * 3), b0a = std::vector<float>(5), w0b = std::vector<float>(2 * 5),
                     b0b = std::vector<float>(2), w1a = std::vector<float>(5 * 5), b1a = std::vector<float>(5),
                     w1b = std::vector<float>(1 * 5), b1b = std::vector<float>(1);
  armloop_nn_dense_f32_params l0[2]{};
  armloop_nn_dense_f32_params l1[2]{};
  int32_t out0[2] = {0, 1};
  int32_t in1[2] = {0, 1};
  int32_t out1[1] = {2};
  double mean5[5] = {0.1, -0.2, 0.3, 0.0, 0.0}, inv5[5] = {2.0, 2.0, 2.0, 1.0, 1.0};
  double omean[2] = {0.1, -0.1}, ostd[2] = {0.5, 0.7};
  double qdef[kJoints] = {0.0, 0.0, 0.0, 0.25};
  double lo[kJoints] = {-10.0, -10.0, -10.0, -10.0}, hi[kJoints] = {10.0, 10.0, 10.0, 10.0};
  armloop_nn_ik_seed_f32_stage stages[2]{};
  armloop_nn_ik_seed_f32_model model{};

  F32Model() {
    auto fill = [](std::vector<float>& v, float s) {
      for (size_t i = 0; i < v.size(); ++i) v[i] = s * std::sin(1.7f * static_cast<float>(i) + s);
    };
    fill(w0a, 0.9f), fill(b0a, 0.3f), fill(w0b, 1.1f), fill(b0b, 0.2f);
    fill(w1a, 0.8f), fill(b1a, 0.1f), fill(w1b, 1.3f), fill(b1b, 0.4f);
    l0[0] = {3, 5, w0a.data(), b0a.data()};
    l0[1] = {5, 2, w0b.data(), b0b.data()};
    l1[0] = {5, 5, w1a.data(), b1a.data()};
    l1[1] = {5, 1, w1b.data(), b1b.data()};
    stages[0] = {3, 2, nullptr, out0, mean5, inv5, omean, ostd, 2, l0};
    stages[1] = {5, 1, in1, out1, mean5, inv5, omean, ostd, 2, l1};
    model = {"test_f32", kJoints, 2, qdef, lo, hi, stages};
  }
};

alignas(64) unsigned char g_scratch[4096];

TEST(IkSeed, F32ValidModelRunsWithoutAllocating) {
  F32Model m;
  ASSERT_EQ(armloop_nn_ik_seed_f32_validate(&m.model), ARMLOOP_NN_OK);
  ASSERT_LE(armloop_nn_ik_seed_f32_buffer_size(&m.model), sizeof g_scratch);
  const float target[3] = {0.2f, -0.3f, 0.4f};
  float q[kJoints];
  {
    armloop::testing::MallocGuard guard;
    for (int i = 0; i < 100; ++i) ASSERT_EQ(armloop_nn_ik_seed_f32_run(&m.model, g_scratch, target, q), ARMLOOP_NN_OK);
    EXPECT_EQ(guard.allocations(), 0u);
  }
  for (int j = 0; j < kJoints; ++j) {
    EXPECT_GE(q[j], m.lo[j]);
    EXPECT_LE(q[j], m.hi[j]);
  }
  EXPECT_EQ(q[3], 0.25f);  // no stage writes joint 3
  m.lo[2] = -6.0;
  m.hi[2] = -5.0;  // the limits clamp what the network says
  ASSERT_EQ(armloop_nn_ik_seed_f32_run(&m.model, g_scratch, target, q), ARMLOOP_NN_OK);
  EXPECT_EQ(q[2], -5.0f);
}

TEST(IkSeed, F32StageOneSeesStageZerosJoints) {
  // Changing stage 0's output bias changes stage 1's answer: the chain is wired.
  F32Model m;
  const float target[3] = {0.2f, -0.3f, 0.4f};
  float a[kJoints], b[kJoints];
  ASSERT_EQ(armloop_nn_ik_seed_f32_run(&m.model, g_scratch, target, a), ARMLOOP_NN_OK);
  m.b0b[0] += 0.3f;
  ASSERT_EQ(armloop_nn_ik_seed_f32_run(&m.model, g_scratch, target, b), ARMLOOP_NN_OK);
  EXPECT_NE(a[0], b[0]);
  EXPECT_NE(a[2], b[2]);
}

TEST(IkSeed, F32BadTargetGivesBadInputAndDefault) {
  F32Model m;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float target[3] = {0.1f, nan, 0.0f};
  float q[kJoints] = {9, 9, 9, 9};
  EXPECT_EQ(armloop_nn_ik_seed_f32_run(&m.model, g_scratch, target, q), ARMLOOP_NN_BAD_INPUT);
  for (int j = 0; j < kJoints; ++j) EXPECT_EQ(q[j], static_cast<float>(m.qdef[j]));
}

TEST(IkSeed, F32ValidateRefusesMalformedModels) {
  {
    F32Model m;
    m.out1[0] = 1;  // joint 1 written twice
    EXPECT_EQ(armloop_nn_ik_seed_f32_validate(&m.model), ARMLOOP_NN_BAD_MODEL);
  }
  {
    F32Model m;
    m.in1[1] = 3;  // input joint 3 is written by no earlier stage
    EXPECT_EQ(armloop_nn_ik_seed_f32_validate(&m.model), ARMLOOP_NN_BAD_MODEL);
  }
  {
    F32Model m;
    m.out0[1] = kJoints;  // out of range
    EXPECT_EQ(armloop_nn_ik_seed_f32_validate(&m.model), ARMLOOP_NN_BAD_MODEL);
  }
  {
    F32Model m;
    m.l0[1].in_features = 4;  // layers do not chain
    EXPECT_EQ(armloop_nn_ik_seed_f32_validate(&m.model), ARMLOOP_NN_BAD_MODEL);
  }
  {
    F32Model m;
    m.w1a[3] = std::numeric_limits<float>::infinity();
    EXPECT_EQ(armloop_nn_ik_seed_f32_validate(&m.model), ARMLOOP_NN_BAD_MODEL);
  }
  {
    F32Model m;
    m.lo[2] = 20.0;  // lower above upper
    EXPECT_EQ(armloop_nn_ik_seed_f32_validate(&m.model), ARMLOOP_NN_BAD_MODEL);
  }
  {
    F32Model m;
    m.model.n_stages = 0;
    EXPECT_EQ(armloop_nn_ik_seed_f32_validate(&m.model), ARMLOOP_NN_BAD_MODEL);
  }
  {
    F32Model m;
    m.stages[0].n_layers = 0;
    EXPECT_EQ(armloop_nn_ik_seed_f32_validate(&m.model), ARMLOOP_NN_BAD_MODEL);
  }
  EXPECT_EQ(armloop_nn_ik_seed_f32_validate(nullptr), ARMLOOP_NN_BAD_MODEL);
}

// One stage, 3 -> 4 (ReLU) -> 2, joints 0 and 1 of 2.
struct S8Model {
  int8_t w0[4 * 3] = {10, -20, 30, 127, 0, -5, -7, 8, 9, 1, 2, 3};
  int32_t b0[4] = {100, -50, 0, 7};
  int32_t m0[4] = {1 << 30, 1 << 30, 1 << 30, 1 << 30};
  int32_t s0[4] = {-14, -14, -14, -14};  // y = acc / 2^15 (the int16 input is 256x finer)
  int8_t w1[2 * 4] = {5, -6, 7, -8, 100, 50, -25, 12};
  int32_t b1[2] = {3, -3};
  armloop_nn_dense_s8_params layers[2]{};
  int32_t out_j[2] = {0, 1};
  double imean[3] = {0.0, 0.0, 0.0}, iinv[3] = {1.0, 1.0, 1.0};
  double omean[2] = {0.0, 0.0}, ostd[2] = {1.0, 1.0};
  double out_scale[2] = {1e-3, 2e-3};
  double qdef[2] = {0.0, 0.0}, lo[2] = {-30.0, -30.0}, hi[2] = {30.0, 30.0};
  armloop_nn_ik_seed_s8_stage stage{};
  armloop_nn_ik_seed_s8_model model{};

  S8Model() {
    layers[0] = {3, 4, w0, b0, m0, s0};
    layers[1] = {4, 2, w1, b1, nullptr, nullptr};
    stage = {3, 2, nullptr, out_j, imean, iinv, omean, ostd, 0.01, 2, layers, out_scale};
    model = {"test_s8", 2, 1, qdef, lo, hi, &stage};
  }
};

TEST(IkSeed, S8MatchesAHandComputedNetwork) {
  S8Model m;
  ASSERT_EQ(armloop_nn_ik_seed_s8_validate(&m.model), ARMLOOP_NN_OK);
  const float target[3] = {0.25f, -0.5f, 400.0f};  // int16 x_q = 25, -50, 32767 (clamped from 40000)
  const int32_t xq[3] = {25, -50, 32767};
  int32_t hidden[4];
  for (int r = 0; r < 4; ++r) {
    int64_t acc = m.b0[r];
    for (int k = 0; k < 3; ++k) acc += int64_t{m.w0[r * 3 + k]} * xq[k];
    // requantize with mult 2^30, shift -14: round(acc * 2^30 / 2^45) = round(acc / 2^15), half up
    int64_t y = (acc * (int64_t{1} << 30) + (int64_t{1} << 44)) >> 45;
    y = y < -128 ? -128 : (y > 127 ? 127 : y);
    hidden[r] = y > 0 ? static_cast<int32_t>(y) : 0;  // ReLU
  }
  int32_t want[2];
  for (int r = 0; r < 2; ++r) {
    want[r] = m.b1[r];
    for (int k = 0; k < 4; ++k) want[r] += m.w1[r * 4 + k] * hidden[k];
  }
  float q[2];
  int32_t acc[2];
  {
    armloop::testing::MallocGuard guard;
    ASSERT_EQ(armloop_nn_ik_seed_s8_run_acc(&m.model, g_scratch, target, q, acc), ARMLOOP_NN_OK);
    EXPECT_EQ(guard.allocations(), 0u);
  }
  EXPECT_EQ(acc[0], want[0]);
  EXPECT_EQ(acc[1], want[1]);
  EXPECT_EQ(q[0], static_cast<float>(want[0] * 1e-3));
  EXPECT_EQ(q[1], static_cast<float>(want[1] * 2e-3));
}

TEST(IkSeed, S8ValidateRefusesMalformedModels) {
  {
    S8Model m;
    m.w0[2] = -128;  // int8 weights are symmetric
    EXPECT_EQ(armloop_nn_ik_seed_s8_validate(&m.model), ARMLOOP_NN_BAD_MODEL);
  }
  {
    S8Model m;
    m.layers[0].multiplier = nullptr;  // a hidden layer needs its requantisation
    EXPECT_EQ(armloop_nn_ik_seed_s8_validate(&m.model), ARMLOOP_NN_BAD_MODEL);
  }
  {
    S8Model m;
    m.m0[1] = 12345;  // multiplier outside [2^30, 2^31)
    EXPECT_EQ(armloop_nn_ik_seed_s8_validate(&m.model), ARMLOOP_NN_BAD_MODEL);
  }
  {
    S8Model m;
    m.stage.input_scale = 0.0;
    EXPECT_EQ(armloop_nn_ik_seed_s8_validate(&m.model), ARMLOOP_NN_BAD_MODEL);
  }
  {
    S8Model m;
    m.b1[0] = INT32_MAX;  // the accumulator could overflow
    EXPECT_EQ(armloop_nn_ik_seed_s8_validate(&m.model), ARMLOOP_NN_BAD_MODEL);
  }
  {
    S8Model m;
    m.b0[0] = INT32_MAX - 3 * 127 * 128;  // fits an int8 input, not the int16 one layer 0 reads
    EXPECT_EQ(armloop_nn_ik_seed_s8_validate(&m.model), ARMLOOP_NN_BAD_MODEL);
  }
  {
    S8Model m;
    m.out_scale[1] = std::numeric_limits<double>::quiet_NaN();
    EXPECT_EQ(armloop_nn_ik_seed_s8_validate(&m.model), ARMLOOP_NN_BAD_MODEL);
  }
}

TEST(IkSeed, S8BadTargetZeroesAccumulators) {
  S8Model m;
  const float target[3] = {std::numeric_limits<float>::infinity(), 0.0f, 0.0f};
  float q[2] = {7, 7};
  int32_t acc[2] = {7, 7};
  EXPECT_EQ(armloop_nn_ik_seed_s8_run_acc(&m.model, g_scratch, target, q, acc), ARMLOOP_NN_BAD_INPUT);
  EXPECT_EQ(acc[0], 0);
  EXPECT_EQ(acc[1], 0);
  EXPECT_EQ(q[0], 0.0f);
}

}  // namespace
