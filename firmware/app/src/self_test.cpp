#include "armloop/app/self_test.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "armloop/core/asmc.hpp"
#include "armloop/core/twolink_defaults.hpp"
#include "armloop/core/twolink_model.hpp"
#include "armloop/learned/model_registry.hpp"
#include "asmc_reference.h"  // generated in the build tree
#include "twolink_gru_f32_vectors.h"
#include "twolink_gru_s8_vectors.h"
#include "twolink_lstm_f32_vectors.h"
#include "twolink_lstm_s8_vectors.h"

namespace armloop::app {
namespace {

using learned::Cell;
using learned::Precision;

// The tolerances of tests/cpp/learned/test_golden_vectors.cpp (and
// tests/python/test_nn_export.py): f32 against torch within 2e-5 output
// standard deviations + 1e-5 relative; s8 against the exporter's integer
// reference, which the int8 path reproduces exactly up to the final double
// de-normalisation.
constexpr double kF32AtolNorm = 2e-5;
constexpr double kF32Rtol = 1e-5;
constexpr double kS8Rtol = 1e-9;
// ASMC: double arithmetic on both sides, only libm's sin/cos and the order
// of a few additions differ; 1e-9 relative is far below any real error (a
// wrong term or gain moves tau by >= 1e-3 relative).
constexpr double kAsmcRtol = 1e-9;

template <int Steps>
int check_vectors(std::FILE* out, Cell cell, Precision precision, const double (&input)[Steps][6],
                  const double (&expected)[Steps][2]) {
  const auto net = learned::make_net(cell, precision);
  const double* output_std =
      precision == Precision::kF32 ? learned::f32_model(cell).output_std : learned::s8_model(cell).output_std;
  double worst = 0.0;  // max |error| / tolerance
  int first_bad = -1;
  const auto start = std::chrono::steady_clock::now();
  for (int k = 0; k < Steps; ++k) {
    const double* x = input[k];
    Vec2 tau;
    if (!net->step(Vec2(x[0], x[1]), Vec2(x[2], x[3]), Vec2(x[4], x[5]), tau)) {
      if (first_bad < 0) first_bad = k;
      worst = INFINITY;
      break;
    }
    for (int j = 0; j < 2; ++j) {
      const double want = expected[k][j];
      const double tolerance = precision == Precision::kF32
                                   ? kF32AtolNorm * output_std[j] + kF32Rtol * std::fabs(want)
                                   : kS8Rtol * std::fabs(want) + 1e-12;
      const double ratio = std::fabs(tau(j) - want) / tolerance;
      if (!(ratio <= 1.0) && first_bad < 0) first_bad = k;  // NaN fails too
      worst = std::isnan(ratio) ? INFINITY : std::max(worst, ratio);
    }
  }
  const double us_per_step =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count() / Steps;
  const bool ok = worst <= 1.0;
  std::fprintf(out, "%-4s nn %-18s %d steps vs %s: max error %.3g of tolerance, %.1f us/step\n",
               ok ? "PASS" : "FAIL", net->name().c_str(), Steps,
               precision == Precision::kF32 ? "torch" : "integer reference", worst, us_per_step);
  if (first_bad >= 0) std::fprintf(out, "     first failing step %d\n", first_bad);
  return ok ? 0 : 1;
}

int check_asmc(std::FILE* out) {
  const AsmcGains<2> gains = paper_asmc_gains(twolink_default_tau_max());
  const TwoLinkModel model(TwoLinkParams::slotine_li());
  AsmcState<2> state;
  AsmcOutput<2> result;
  double worst = 0.0;
  int first_bad = -1;
  bool clamped = false;
  for (int k = 0; k < ARMLOOP_ASMC_REF_STEPS; ++k) {
    const armloop_asmc_ref_step& r = armloop_asmc_ref[k];
    Reference<2> ref;
    ref.q = Vec2(r.q_d[0], r.q_d[1]);
    ref.dq = Vec2(r.dq_d[0], r.dq_d[1]);
    ref.ddq = Vec2(r.ddq_d[0], r.ddq_d[1]);
    asmc_step<2>(gains, model, ARMLOOP_ASMC_REF_DT, state, Vec2(r.q[0], r.q[1]), Vec2(r.dq[0], r.dq[1]),
                 ref, result);
    for (int j = 0; j < 2; ++j) {
      const double pairs[3][2] = {{result.sliding.S(j), r.S[j]},
                                  {state.int_S(j), r.int_S[j]},
                                  {result.tau(j), r.tau[j]}};
      for (const auto& p : pairs) {
        const double ratio = std::fabs(p[0] - p[1]) / (kAsmcRtol * std::max(1.0, std::fabs(p[1])));
        if (!(ratio <= 1.0) && first_bad < 0) first_bad = k;
        worst = std::isnan(ratio) ? INFINITY : std::max(worst, ratio);
      }
      if (std::fabs(state.int_S(j)) == gains.integral_torque_limit(j) / gains.Gamma(j)) clamped = true;
    }
  }
  const bool ok = worst <= 1.0 && clamped;
  std::fprintf(out, "%-4s asmc %d steps vs the model equations (S, int S, tau): max error %.3g of tolerance "
               "(%.0e relative), anti-windup clamp %s\n",
               ok ? "PASS" : "FAIL", ARMLOOP_ASMC_REF_STEPS, worst, kAsmcRtol, clamped ? "reached" : "NOT reached");
  if (first_bad >= 0) std::fprintf(out, "     first failing step %d\n", first_bad);
  return ok ? 0 : 1;
}

}  // namespace

int run_self_test(std::FILE* out) {
  std::fprintf(out, "armloop_firmware self-test (NN kernels: %s)\n", armloop_nn_kernel_path());
  int failed = 0, checks = 0;
  const auto count = [&](int result) {
    ++checks;
    failed += result;
  };
  count(check_vectors(out, Cell::kLstm, Precision::kF32, twolink_lstm_f32_vectors_input,
                      twolink_lstm_f32_vectors_tau_torch));
  count(check_vectors(out, Cell::kGru, Precision::kF32, twolink_gru_f32_vectors_input,
                      twolink_gru_f32_vectors_tau_torch));
  count(check_vectors(out, Cell::kLstm, Precision::kS8, twolink_lstm_s8_vectors_input,
                      twolink_lstm_s8_vectors_tau));
  count(check_vectors(out, Cell::kGru, Precision::kS8, twolink_gru_s8_vectors_input,
                      twolink_gru_s8_vectors_tau));
  count(check_asmc(out));
  std::fprintf(out, "self-test summary: %d of %d checks passed%s\n", checks - failed, checks,
               failed == 0 ? "" : " (FAILED)");
  return failed;
}

}  // namespace armloop::app
