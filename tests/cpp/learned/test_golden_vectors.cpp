// The adapters against the exporter's golden vectors (firmware/models/
// *_vectors.h): the raw features go in as (q, dq, qdd) through the
// InverseDynamicsNet interface, so a wrong feature order or a lost state
// shows here against torch (f32) and the integer reference (s8). Tolerances
// are those of tests/python/test_nn_export.py.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "armloop/learned/model_registry.hpp"
#include "twolink_gru_f32_vectors.h"
#include "twolink_gru_s8_vectors.h"
#include "twolink_lstm_f32_vectors.h"
#include "twolink_lstm_s8_vectors.h"

namespace armloop::learned {
namespace {

constexpr double kF32AtolNorm = 2e-5;  // x output_std
constexpr double kF32Rtol = 1e-5;
constexpr double kS8Rtol = 1e-9;

template <int Steps>
void expect_vectors(Cell cell, Precision precision, const double (&input)[Steps][6],
                    const double (&expected)[Steps][2]) {
  const auto net = make_net(cell, precision);
  const double* output_std =
      precision == Precision::kF32 ? f32_model(cell).output_std : s8_model(cell).output_std;
  for (int k = 0; k < Steps; ++k) {
    const double* x = input[k];
    Vec2 tau;
    ASSERT_TRUE(net->step(Vec2(x[0], x[1]), Vec2(x[2], x[3]), Vec2(x[4], x[5]), tau)) << "step " << k;
    for (int j = 0; j < 2; ++j) {
      const double want = expected[k][j];
      const double tolerance = precision == Precision::kF32
                                   ? kF32AtolNorm * output_std[j] + kF32Rtol * std::fabs(want)
                                   : kS8Rtol * std::fabs(want) + 1e-12;
      ASSERT_NEAR(tau(j), want, tolerance) << net->name() << " step " << k << " joint " << j + 1;
    }
  }
}

TEST(GoldenVectors, LstmF32MatchesTorch) {
  expect_vectors(Cell::kLstm, Precision::kF32, twolink_lstm_f32_vectors_input,
                 twolink_lstm_f32_vectors_tau_torch);
}
TEST(GoldenVectors, GruF32MatchesTorch) {
  expect_vectors(Cell::kGru, Precision::kF32, twolink_gru_f32_vectors_input,
                 twolink_gru_f32_vectors_tau_torch);
}
TEST(GoldenVectors, LstmS8MatchesTheIntegerReference) {
  expect_vectors(Cell::kLstm, Precision::kS8, twolink_lstm_s8_vectors_input, twolink_lstm_s8_vectors_tau);
}
TEST(GoldenVectors, GruS8MatchesTheIntegerReference) {
  expect_vectors(Cell::kGru, Precision::kS8, twolink_gru_s8_vectors_input, twolink_gru_s8_vectors_tau);
}

}  // namespace
}  // namespace armloop::learned
