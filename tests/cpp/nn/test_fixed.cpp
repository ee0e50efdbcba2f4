// Integer primitives of docs/nn_runtime.md: rshift_round, requantize,
// saturation, and requantisation through dense_s8 at its rounding edges.
#include <gtest/gtest.h>

#include <climits>
#include <cstdint>

#include "nn_fixed.h"
#include "nn_test_support.hpp"

namespace {

__extension__ typedef __int128 i128;

// round half up of v / 2^r by floor division, in 128 bits
int64_t wide_rshift_round(i128 v, int r) {
  const i128 d = static_cast<i128>(1) << r;
  i128 q = (v + d / 2) / d;
  if ((v + d / 2) % d != 0 && (v + d / 2) < 0) q -= 1;  // floor, not truncation
  return static_cast<int64_t>(q);
}

TEST(Fixed, ArithmeticShiftOfNegativeValues) {
  // the runtime's static check holds; these are the values it relies on
  const int32_t m5 = -5;
  const int64_t m5l = -5;
  EXPECT_EQ(m5 >> 1, -3);
  EXPECT_EQ(m5l >> 1, -3);
}

TEST(Fixed, RshiftRoundIsRoundHalfUp) {
  EXPECT_EQ(armloop_nn_rshift_round32(3, 1), 2);    // 1.5 -> 2
  EXPECT_EQ(armloop_nn_rshift_round32(-3, 1), -1);  // -1.5 -> -1
  EXPECT_EQ(armloop_nn_rshift_round32(1, 1), 1);    // 0.5 -> 1
  EXPECT_EQ(armloop_nn_rshift_round32(-1, 1), 0);   // -0.5 -> 0
  EXPECT_EQ(armloop_nn_rshift_round32(-2, 1), -1);
  EXPECT_EQ(armloop_nn_rshift_round32(383, 8), 1);  // 1.496 -> 1
  EXPECT_EQ(armloop_nn_rshift_round32(384, 8), 2);  // 1.5 -> 2
  EXPECT_EQ(armloop_nn_rshift_round32(-384, 8), -1);
  EXPECT_EQ(armloop_nn_rshift_round32(-385, 8), -2);
  EXPECT_EQ(armloop_nn_rshift_round32(32767 * 32767, 15), 32766);
  EXPECT_EQ(armloop_nn_rshift_round64(INT64_C(3) << 40, 41), 2);
  EXPECT_EQ(armloop_nn_rshift_round64(-(INT64_C(3) << 40), 41), -1);
  for (int32_t v = -70000; v <= 70000; v += 7)
    for (int r = 1; r <= 16; ++r) ASSERT_EQ(armloop_nn_rshift_round32(v, r), wide_rshift_round(v, r)) << v << " " << r;
}

TEST(Fixed, RequantizeEdges) {
  const int32_t half = INT32_C(1) << 30;
  // mult = 2^30, shift = 0: r = 31, acc / 2 rounded half up
  EXPECT_EQ(armloop_nn_requantize(3, half, 0), 2);
  EXPECT_EQ(armloop_nn_requantize(-3, half, 0), -1);
  EXPECT_EQ(armloop_nn_requantize(1, half, 0), 1);
  EXPECT_EQ(armloop_nn_requantize(-1, half, 0), 0);
  // mult = 0: the effectively-zero multiplier
  EXPECT_EQ(armloop_nn_requantize(INT32_MAX, 0, 0), 0);
  EXPECT_EQ(armloop_nn_requantize(INT32_MIN, 0, 0), 0);
  // r = 1 (shift 30) and r = 62 (shift -31), at the int32 extremes
  const int32_t mmax = INT32_MAX;
  for (int32_t acc : {INT32_MIN, INT32_MIN + 1, -1, 0, 1, INT32_MAX}) {
    for (int32_t mult : {0, half, half + 1, mmax}) {
      for (int32_t shift : {30, 29, 0, -1, -20, -30, -31}) {
        const int r = 31 - shift;
        EXPECT_EQ(armloop_nn_requantize(acc, mult, shift), wide_rshift_round(static_cast<i128>(acc) * mult, r))
            << acc << " " << mult << " " << shift;
      }
    }
  }
  // 2^31 - 1 times 2^31 - 1 with r = 1 is near 2^61: no overflow of the rounding add
  EXPECT_EQ(armloop_nn_requantize(INT32_MAX, mmax, 30),
            wide_rshift_round(static_cast<i128>(INT32_MAX) * INT32_MAX, 1));
}

TEST(Fixed, RequantizeRandomAgainstWideReference) {
  nntest::Rng rng(1234);
  for (int i = 0; i < 200000; ++i) {
    const int32_t acc = rng.uniform_int(INT32_MIN, INT32_MAX);
    const int32_t mult = rng.uniform_int(0, 9) == 0 ? 0 : rng.uniform_int(INT32_C(1) << 30, INT32_MAX);
    const int32_t shift = rng.uniform_int(-31, 30);
    ASSERT_EQ(armloop_nn_requantize(acc, mult, shift), wide_rshift_round(static_cast<i128>(acc) * mult, 31 - shift));
  }
}

TEST(Fixed, Saturation) {
  EXPECT_EQ(armloop_nn_sat8(-129), -128);
  EXPECT_EQ(armloop_nn_sat8(-128), -128);
  EXPECT_EQ(armloop_nn_sat8(127), 127);
  EXPECT_EQ(armloop_nn_sat8(128), 127);
  EXPECT_EQ(armloop_nn_sat8(INT64_MIN), -128);
  EXPECT_EQ(armloop_nn_sat8(INT64_MAX), 127);
  EXPECT_EQ(armloop_nn_sat16(-32769), -32768);
  EXPECT_EQ(armloop_nn_sat16(32767), 32767);
  EXPECT_EQ(armloop_nn_sat16(32768), 32767);
  EXPECT_EQ(armloop_nn_sat16(INT64_C(1) << 40), 32767);
  EXPECT_EQ(armloop_nn_sat16(-(INT64_C(1) << 40)), -32768);
}

// dense_s8 with one input and weight 1: y = sat8(requantize(b + x, mult, shift)).
TEST(Fixed, DenseS8RoundsHalfUpAndSaturates) {
  const int8_t w[4] = {1, 1, 127, -127};
  const int32_t b[4] = {0, 0, 0, 0};
  const int32_t mult[4] = {INT32_C(1) << 30, INT32_C(1) << 30, INT32_C(1) << 30, INT32_C(1) << 30};
  const int32_t shift_half[4] = {0, 0, 1, 1};  // rows 0, 1: acc / 2; rows 2, 3: acc * 1
  armloop_nn_dense_s8_params p{1, 4, w, b, mult, shift_half};
  const struct {
    int8_t x;
    int8_t y0;
    int8_t y2;
    int8_t y3;
  } cases[] = {
      {3, 2, 127, -128}, {-3, -1, -128, 127}, {1, 1, 127, -127}, {-1, 0, -127, 127}, {127, 64, 127, -128},
      {-128, -64, -128, 127}, {0, 0, 0, 0},
  };
  for (const auto& c : cases) {
    int8_t y[4] = {};
    armloop_nn_dense_s8(&p, &c.x, y);
    EXPECT_EQ(y[0], c.y0) << int{c.x};
    EXPECT_EQ(y[1], c.y0) << int{c.x};
    EXPECT_EQ(y[2], c.y2) << int{c.x};
    EXPECT_EQ(y[3], c.y3) << int{c.x};
  }
}

TEST(Fixed, QuantizeMultiplierMatchesTheExporterRule) {
  // the test-side port of intref.quantize_multiplier (used to build test models)
  EXPECT_EQ(nntest::quantize_multiplier(0.5), std::make_pair(INT32_C(1) << 30, 0));
  EXPECT_EQ(nntest::quantize_multiplier(1.0), std::make_pair(INT32_C(1) << 30, 1));
  EXPECT_EQ(nntest::quantize_multiplier(0.0), std::make_pair(0, 0));
  EXPECT_EQ(nntest::quantize_multiplier(std::ldexp(1.0, -40)), std::make_pair(0, 0));  // 31 - e > 62
  const auto q = nntest::quantize_multiplier(0.0123);
  EXPECT_NEAR(std::ldexp(static_cast<double>(q.first), q.second - 31), 0.0123, 1e-11);
  // requantising by it reproduces the real product closely
  EXPECT_NEAR(static_cast<double>(armloop_nn_requantize(100000, q.first, q.second)), 1230.0, 0.51);
}

}  // namespace
