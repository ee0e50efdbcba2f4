// Activations: the two 513-entry tables against their formula, the Q15
// interpolation over all 65536 inputs (scalar and every vector path), and
// the float sigmoid / tanh of every path against double precision.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "nn_test_support.hpp"

namespace {

double logistic(double x) { return 1.0 / (1.0 + std::exp(-x)); }

TEST(Activation, TablesFollowTheirFormula) {
  // T[j] = round_half_even(32767 * fn(-16 + j / 16)) in double
  for (int j = 0; j < ARMLOOP_NN_TABLE_SIZE; ++j) {
    const double x = -16.0 + j / 16.0;
    EXPECT_EQ(armloop_nn_sigmoid_table[j], static_cast<int16_t>(std::nearbyint(32767.0 * logistic(x)))) << j;
    EXPECT_EQ(armloop_nn_tanh_table[j], static_cast<int16_t>(std::nearbyint(32767.0 * std::tanh(x)))) << j;
  }
  EXPECT_EQ(armloop_nn_sigmoid_table[0], 0);
  EXPECT_EQ(armloop_nn_sigmoid_table[256], 16384);  // 16383.5, half to even
  EXPECT_EQ(armloop_nn_sigmoid_table[512], 32767);
  EXPECT_EQ(armloop_nn_tanh_table[0], -32767);
  EXPECT_EQ(armloop_nn_tanh_table[256], 0);
  EXPECT_EQ(armloop_nn_tanh_table[512], 32767);
}

TEST(Activation, Q15MatchesTheInterpolationOnAllInputs) {
  for (int32_t v = -32768; v <= 32767; ++v) {
    const auto q = static_cast<int16_t>(v);
    ASSERT_EQ(armloop_nn_sigmoid_q15(q), nntest::ref_sigmoid_q15(v)) << v;
    ASSERT_EQ(armloop_nn_tanh_q15(q), nntest::ref_tanh_q15(v)) << v;
  }
}

TEST(Activation, Q15IsMonotonicBoundedAndClose) {
  int32_t prev_s = -1, prev_t = -32768;
  double worst_s = 0.0, worst_t = 0.0;
  for (int32_t v = -32768; v <= 32767; ++v) {
    const int32_t s = armloop_nn_sigmoid_q15(static_cast<int16_t>(v));
    const int32_t t = armloop_nn_tanh_q15(static_cast<int16_t>(v));
    ASSERT_GE(s, prev_s) << v;
    ASSERT_GE(t, prev_t) << v;
    ASSERT_GE(s, 0);
    ASSERT_LE(s, 32767);
    ASSERT_GE(t, -32767);
    ASSERT_LE(t, 32767);
    prev_s = s;
    prev_t = t;
    const double x = v / 2048.0;
    worst_s = std::max(worst_s, std::abs(s / 32768.0 - logistic(x)));
    worst_t = std::max(worst_t, std::abs(t / 32768.0 - std::tanh(x)));
    // odd symmetry of tanh up to the half-up rounding
    if (v > -32768) {
      ASSERT_LE(std::abs(t + armloop_nn_tanh_q15(static_cast<int16_t>(-v))), 1) << v;
    }
  }
  EXPECT_LT(worst_s, 1e-4);  // interpolation (h = 1/16) and the 32767 scale
  EXPECT_LT(worst_t, 5e-4);
  EXPECT_EQ(armloop_nn_sigmoid_q15(0), 16384);
  EXPECT_EQ(armloop_nn_tanh_q15(0), 0);
}

TEST(Activation, EveryPathGivesTheSameQ15) {
  std::vector<int16_t> in(65536 + 13);
  for (size_t i = 0; i < in.size(); ++i) in[i] = static_cast<int16_t>(static_cast<int32_t>(i % 65536) - 32768);
  for (const armloop_nn_kernels* k : nntest::variants()) {
    for (size_t n : {in.size(), size_t{1}, size_t{7}, size_t{15}, size_t{16}, size_t{17}, size_t{31}, size_t{33}}) {
      const size_t n_use = std::min(n, in.size());
      std::vector<int16_t> s(n_use), t(n_use);
      k->sigmoid_q15(in.data(), s.data(), static_cast<int32_t>(n_use));
      k->tanh_q15(in.data(), t.data(), static_cast<int32_t>(n_use));
      for (size_t i = 0; i < n_use; ++i) {
        ASSERT_EQ(s[i], armloop_nn_sigmoid_q15(in[i])) << k->name << " " << i;
        ASSERT_EQ(t[i], armloop_nn_tanh_q15(in[i])) << k->name << " " << i;
      }
    }
    // in place
    std::vector<int16_t> v(in.begin(), in.begin() + 1000);
    k->sigmoid_q15(v.data(), v.data(), 1000);
    for (size_t i = 0; i < 1000; ++i) ASSERT_EQ(v[i], armloop_nn_sigmoid_q15(in[i])) << k->name;
  }
}

std::vector<float> float_probe_points() {
  std::vector<float> x;
  for (int i = -40000; i <= 40000; ++i) x.push_back(static_cast<float>(i) * 1e-3f);  // [-40, 40]
  for (float v : {0.0f, -0.0f, 1e-30f, -1e-30f, 1e-8f, -1e-8f, 3e-4f, 0.6249f, 0.625f, 0.6251f, 9.0f, 20.0f, 88.0f,
                  89.0f, 100.0f, 1e10f, std::numeric_limits<float>::max(), std::numeric_limits<float>::infinity()}) {
    x.push_back(v);
    x.push_back(-v);
  }
  return x;
}

TEST(Activation, EveryPathsFloatSigmoidAndTanhAreWithinAFewUlp) {
  const std::vector<float> x = float_probe_points();
  for (const armloop_nn_kernels* k : nntest::variants()) {
    std::vector<float> s(x.size()), t(x.size());
    k->sigmoid_f32(x.data(), s.data(), static_cast<int32_t>(x.size()));
    k->tanh_f32(x.data(), t.data(), static_cast<int32_t>(x.size()));
    double worst_s = 0.0, worst_t = 0.0;
    for (size_t i = 0; i < x.size(); ++i) {
      const double xs = x[i];
      const double rs = std::isinf(xs) ? (xs > 0 ? 1.0 : 0.0) : logistic(xs);
      const double rt = std::tanh(xs);
      // error in units of float epsilon at the result's magnitude (at least 2^-24 absolute)
      const double es = std::abs(s[i] - rs) / std::max(std::abs(rs) * 0x1p-23, 0x1p-24 * 0x1p-23);
      const double et = std::abs(t[i] - rt) / std::max(std::abs(rt) * 0x1p-23, 0x1p-24 * 0x1p-23);
      ASSERT_TRUE(std::abs(s[i] - rs) <= 4e-7 * std::max(1.0, std::abs(rs)) || es <= 8.0)
          << k->name << " sigmoid(" << xs << ") = " << s[i] << " vs " << rs;
      ASSERT_LE(std::abs(t[i] - rt), 4e-7 * std::max(1e-6, std::abs(rt)) + 1e-30)
          << k->name << " tanh(" << xs << ") = " << t[i] << " vs " << rt;
      ASSERT_GE(s[i], 0.0f);
      ASSERT_LE(s[i], 1.0f);
      ASSERT_LE(std::abs(t[i]), 1.0f);
      if (std::abs(rs) > 1e-30) worst_s = std::max(worst_s, es);
      worst_t = std::max(worst_t, et);
    }
    RecordProperty(std::string(k->name) + "_sigmoid_worst_eps", std::to_string(worst_s));
    RecordProperty(std::string(k->name) + "_tanh_worst_eps", std::to_string(worst_t));
  }
}

}  // namespace
