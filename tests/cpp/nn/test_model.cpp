// Whole networks: validate() rejects bad shapes, pointers and integers;
// the s8 step reproduces the int64 reference's head accumulators bit for
// bit; the f32 step agrees with the float reference; reset; a non-finite
// input gives BAD_INPUT, zeros out and an untouched state; no heap
// allocation in a step; every path gives the same integers.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "malloc_guard.hpp"
#include "nn_test_models.hpp"

namespace {

using nntest::AlignedBuffer;
using nntest::NetF32;
using nntest::NetS8;
using nntest::Rng;

constexpr armloop_nn_cell kCells[] = {ARMLOOP_NN_CELL_LSTM, ARMLOOP_NN_CELL_GRU};
const char* cell_name(armloop_nn_cell c) { return c == ARMLOOP_NN_CELL_LSTM ? "lstm" : "gru"; }

// ---- validate -------------------------------------------------------------------

TEST(Model, ValidNetworksValidate) {
  Rng rng(41);
  for (armloop_nn_cell c : kCells) {
    NetS8 q(rng, c, 6, 200, 50, 2);
    NetF32 f(rng, c, 6, 200, 50, 2);
    EXPECT_EQ(armloop_nn_rnn_s8_validate(&q.m), ARMLOOP_NN_OK) << cell_name(c);
    EXPECT_EQ(armloop_nn_rnn_f32_validate(&f.m), ARMLOOP_NN_OK) << cell_name(c);
    NetS8 q2(rng, c, 7, 13, 5, 3);
    NetF32 f2(rng, c, 7, 13, 5, 3);
    EXPECT_EQ(armloop_nn_rnn_s8_validate(&q2.m), ARMLOOP_NN_OK) << cell_name(c);
    EXPECT_EQ(armloop_nn_rnn_f32_validate(&f2.m), ARMLOOP_NN_OK) << cell_name(c);
  }
  EXPECT_EQ(armloop_nn_rnn_s8_validate(nullptr), ARMLOOP_NN_BAD_MODEL);
  EXPECT_EQ(armloop_nn_rnn_f32_validate(nullptr), ARMLOOP_NN_BAD_MODEL);
}

TEST(Model, F32ValidateRejectsBadShapesAndPointers) {
  Rng rng(42);
  for (armloop_nn_cell c : kCells) {
    const bool lstm = c == ARMLOOP_NN_CELL_LSTM;
    const std::vector<std::pair<std::string, std::function<void(NetF32&)>>> breaks = {
        {"cell 0", [](NetF32& n) { n.m.cell = static_cast<armloop_nn_cell>(0); }},
        {"cell swapped", [lstm](NetF32& n) { n.m.cell = lstm ? ARMLOOP_NN_CELL_GRU : ARMLOOP_NN_CELL_LSTM; }},
        {"both layers", [lstm](NetF32& n) {
           if (lstm)
             n.m.gru = reinterpret_cast<const armloop_nn_gru_f32_params*>(n.m.lstm);
           else
             n.m.lstm = reinterpret_cast<const armloop_nn_lstm_f32_params*>(n.m.gru);
         }},
        {"no layer", [](NetF32& n) { n.m.lstm = nullptr, n.m.gru = nullptr; }},
        {"input 0", [](NetF32& n) { n.m.input_size = 0; }},
        {"hidden -1", [](NetF32& n) { n.m.hidden_size = -1; }},
        {"fc too big", [](NetF32& n) { n.m.fc_size = ARMLOOP_NN_MAX_FEATURES + 1; }},
        {"output 0", [](NetF32& n) { n.m.output_size = 0; }},
        {"rnn input size", [lstm](NetF32& n) { lstm ? --n.lstm->p.input_size : --n.gru->p.input_size; }},
        {"rnn hidden size", [lstm](NetF32& n) { lstm ? ++n.lstm->p.hidden_size : ++n.gru->p.hidden_size; }},
        {"rnn weight_hh", [lstm](NetF32& n) { lstm ? (n.lstm->p.weight_hh = nullptr) : (n.gru->p.weight_hh = nullptr); }},
        {"rnn weight_ih", [lstm](NetF32& n) { lstm ? (n.lstm->p.weight_ih = nullptr) : (n.gru->p.weight_ih = nullptr); }},
        {"rnn bias", [lstm](NetF32& n) { lstm ? (n.lstm->p.bias = nullptr) : (n.gru->p.bias_hh = nullptr); }},
        {"fc in", [](NetF32& n) { ++n.m.fc.in_features; }},
        {"fc out", [](NetF32& n) { ++n.m.fc.out_features; }},
        {"fc weight", [](NetF32& n) { n.m.fc.weight = nullptr; }},
        {"head in", [](NetF32& n) { --n.m.head.in_features; }},
        {"head out", [](NetF32& n) { ++n.m.head.out_features; }},
        {"head bias", [](NetF32& n) { n.m.head.bias = nullptr; }},
        {"input mean", [](NetF32& n) { n.m.input_mean = nullptr; }},
        {"input inv std", [](NetF32& n) { n.m.input_inv_std = nullptr; }},
        {"output mean", [](NetF32& n) { n.m.output_mean = nullptr; }},
        {"output std", [](NetF32& n) { n.m.output_std = nullptr; }},
        {"inv std nan", [](NetF32& n) { n.norm.in_inv_std[2] = std::nan(""); }},
        {"output std inf", [](NetF32& n) { n.norm.out_std[1] = std::numeric_limits<double>::infinity(); }},
        {"rnn weight nan", [lstm](NetF32& n) { (lstm ? n.lstm->whh : n.gru->whh)[7] = std::nanf(""); }},
        {"rnn bias inf", [lstm](NetF32& n) {
           (lstm ? n.lstm->bias : n.gru->bih)[0] = std::numeric_limits<float>::infinity();
         }},
        {"fc weight nan", [](NetF32& n) { n.fcw[3] = std::nanf(""); }},
        {"head bias inf", [](NetF32& n) { n.hb[1] = -std::numeric_limits<float>::infinity(); }},
    };
    for (const auto& [what, brk] : breaks) {
      NetF32 n(rng, c, 6, 20, 5, 2);
      ASSERT_EQ(armloop_nn_rnn_f32_validate(&n.m), ARMLOOP_NN_OK);
      brk(n);
      EXPECT_EQ(armloop_nn_rnn_f32_validate(&n.m), ARMLOOP_NN_BAD_MODEL) << cell_name(c) << ": " << what;
    }
  }
}

TEST(Model, S8ValidateRejectsBadShapesPointersAndIntegers) {
  Rng rng(43);
  for (armloop_nn_cell c : kCells) {
    const bool lstm = c == ARMLOOP_NN_CELL_LSTM;
    auto rq = [lstm](NetS8& n) -> nntest::QuantRows& { return lstm ? n.lstm->ih : n.gru->ih; };
    auto rh = [lstm](NetS8& n) -> nntest::QuantRows& { return lstm ? n.lstm->hh : n.gru->hh; };
    const std::vector<std::pair<std::string, std::function<void(NetS8&)>>> breaks = {
        {"cell 3", [](NetS8& n) { n.m.cell = static_cast<armloop_nn_cell>(3); }},
        {"cell swapped", [lstm](NetS8& n) { n.m.cell = lstm ? ARMLOOP_NN_CELL_GRU : ARMLOOP_NN_CELL_LSTM; }},
        {"no layer", [](NetS8& n) { n.m.lstm = nullptr, n.m.gru = nullptr; }},
        {"hidden 0", [](NetS8& n) { n.m.hidden_size = 0; }},
        {"rnn input size", [lstm](NetS8& n) { lstm ? ++n.lstm->p.input_size : ++n.gru->p.input_size; }},
        {"rnn weight_ih", [lstm](NetS8& n) { lstm ? (n.lstm->p.weight_ih = nullptr) : (n.gru->p.weight_ih = nullptr); }},
        {"rnn bias", [lstm](NetS8& n) { lstm ? (n.lstm->p.bias = nullptr) : (n.gru->p.bias_ih = nullptr); }},
        {"gru bias_hh / lstm hh mult", [lstm](NetS8& n) {
           lstm ? (n.lstm->p.hh_multiplier = nullptr) : (n.gru->p.bias_hh = nullptr);
         }},
        {"ih shift null", [lstm](NetS8& n) { lstm ? (n.lstm->p.ih_shift = nullptr) : (n.gru->p.ih_shift = nullptr); }},
        {"ih mult below 2^30", [rq](NetS8& n) { rq(n).mult[3] = (INT32_C(1) << 30) - 1; }},
        {"ih mult negative", [rq](NetS8& n) { rq(n).mult[0] = -(INT32_C(1) << 30); }},
        {"hh shift 31 (r = 0)", [rh](NetS8& n) { rh(n).shift[5] = 31; }},
        {"hh shift -32 (r = 63)", [rh](NetS8& n) { rh(n).shift[5] = -32; }},
        {"weight -128", [rh](NetS8& n) { rh(n).w[17] = -128; }},
        {"bias overflows int32", [rq](NetS8& n) { rq(n).bias[1] = INT32_MAX - 10; }},
        {"bias underflows int32", [rq](NetS8& n) { rq(n).bias[1] = INT32_MIN + 10; }},
        {"fc mult null", [](NetS8& n) { n.m.fc.multiplier = nullptr; }},
        {"fc shift null", [](NetS8& n) { n.m.fc.shift = nullptr; }},
        {"fc mult", [](NetS8& n) { n.fc.mult[2] = 12345; }},
        {"fc weight -128", [](NetS8& n) { n.fc.w[0] = -128; }},
        {"fc bias null", [](NetS8& n) { n.m.fc.bias = nullptr; }},
        {"head in", [](NetS8& n) { ++n.m.head.in_features; }},
        {"head weight", [](NetS8& n) { n.m.head.weight = nullptr; }},
        {"head out scale null", [](NetS8& n) { n.m.head_out_scale = nullptr; }},
        {"head out scale nan", [](NetS8& n) { n.head_out_scale[0] = std::nan(""); }},
        {"input scale 0", [](NetS8& n) { n.m.input_scale = 0.0; }},
        {"input scale -1", [](NetS8& n) { n.m.input_scale = -1.0; }},
        {"input scale nan", [](NetS8& n) { n.m.input_scale = std::nan(""); }},
        {"input scale inf", [](NetS8& n) { n.m.input_scale = std::numeric_limits<double>::infinity(); }},
        {"input mean null", [](NetS8& n) { n.m.input_mean = nullptr; }},
        {"output std nan", [](NetS8& n) { n.norm.out_std[0] = std::nan(""); }},
    };
    for (const auto& [what, brk] : breaks) {
      NetS8 n(rng, c, 6, 20, 5, 2);
      ASSERT_EQ(armloop_nn_rnn_s8_validate(&n.m), ARMLOOP_NN_OK);
      brk(n);
      EXPECT_EQ(armloop_nn_rnn_s8_validate(&n.m), ARMLOOP_NN_BAD_MODEL) << cell_name(c) << ": " << what;
    }
    // allowed: the head needs no multiplier; mult 0 (effectively-zero multiplier); the extreme shifts
    NetS8 n(rng, c, 6, 20, 5, 2);
    n.m.head.multiplier = nullptr;
    n.m.head.shift = nullptr;
    rq(n).mult[0] = 0;
    rq(n).shift[0] = 0;
    rh(n).shift[1] = 30;
    rh(n).shift[2] = -31;
    rh(n).w[3] = 127;
    rh(n).w[4] = -127;
    EXPECT_EQ(armloop_nn_rnn_s8_validate(&n.m), ARMLOOP_NN_OK) << cell_name(c);
  }
}

// ---- stepping ----------------------------------------------------------------------

struct S8Runner {
  const NetS8& net;
  AlignedBuffer state, scratch;
  explicit S8Runner(const NetS8& n)
      : net(n), state(armloop_nn_rnn_s8_state_size(&n.m)), scratch(armloop_nn_rnn_s8_buffer_size(&n.m)) {
    armloop_nn_rnn_s8_reset(&n.m, state.get());
  }
};

struct F32Runner {
  const NetF32& net;
  AlignedBuffer state, scratch;
  explicit F32Runner(const NetF32& n)
      : net(n), state(armloop_nn_rnn_f32_state_size(&n.m)), scratch(armloop_nn_rnn_f32_buffer_size(&n.m)) {
    armloop_nn_rnn_f32_reset(&n.m, state.get());
  }
};

TEST(Model, S8StepReproducesTheReferenceAccumulators) {
  Rng rng(51);
  const int shapes[][4] = {{6, 200, 50, 2}, {7, 13, 5, 3}, {6, 33, 17, 2}};
  for (armloop_nn_cell c : kCells) {
    for (const auto& s : shapes) {
      NetS8 net(rng, c, s[0], s[1], s[2], s[3]);
      ASSERT_EQ(armloop_nn_rnn_s8_validate(&net.m), ARMLOOP_NN_OK);
      S8Runner run(net);
      nntest::RefS8 ref(net);
      std::vector<double> x(static_cast<size_t>(s[0])), tau(static_cast<size_t>(s[3])), tau_r;
      std::vector<int32_t> acc(static_cast<size_t>(s[3])), acc_r;
      int distinct = 0;
      int32_t last = 0;
      for (int t = 0; t < 400; ++t) {
        nntest::features(t, x.data(), s[0]);
        if (t % 50 == 7) x[0] = 40.0;  // saturates x_q
        if (t % 50 == 9) {
          // inputs exactly on a rounding tie of x_q: z / s_x = k + 0.5
          x[1] = net.norm.in_mean[1] + (3.5 * net.s_x) / net.norm.in_inv_std[1];
        }
        ASSERT_EQ(armloop_nn_rnn_s8_step(&net.m, run.state.get(), run.scratch.get(), x.data(), tau.data(), acc.data()),
                  ARMLOOP_NN_OK);
        ref.step(x.data(), tau_r, acc_r);
        ASSERT_EQ(acc, acc_r) << cell_name(c) << " " << s[1] << " t " << t;
        for (size_t j = 0; j < tau.size(); ++j) ASSERT_DOUBLE_EQ(tau[j], tau_r[j]) << cell_name(c) << " t " << t;
        distinct += acc[0] != last;
        last = acc[0];
      }
      EXPECT_GT(distinct, 100) << "the network output should move with its input";
    }
  }
}

TEST(Model, S8InputQuantisationRoundsHalfUp) {
  // mean 0, inv_std 1, s_x = 1/64: v = x / s_x is exact, so x = (k + 1/2) / 64
  // is an exact tie. floor(v + 0.5) sends it up (to k + 1, also for negative
  // k): the step must equal that of an input just above the tie.
  Rng rng(59);
  const double kUp = std::numeric_limits<double>::infinity();
  for (armloop_nn_cell c : kCells) {
    NetS8 net(rng, c, 6, 24, 8, 2);
    for (size_t i = 0; i < 6; ++i) {
      net.norm.in_mean[i] = 0.0;
      net.norm.in_inv_std[i] = 1.0;
    }
    net.m.input_scale = 1.0 / 64.0;
    int differs_from_below = 0;
    for (int kq = -120; kq <= 120; kq += 7) {
      const double tie = (kq + 0.5) / 64.0;
      auto acc_of = [&](double x0) {
        S8Runner run(net);
        double x[6] = {x0, -x0, 0.5 * x0, 0.0, 0.25, -0.25}, tau[2];
        int32_t acc[2];
        EXPECT_EQ(armloop_nn_rnn_s8_step(&net.m, run.state.get(), run.scratch.get(), x, tau, acc), ARMLOOP_NN_OK);
        return std::vector<int32_t>(acc, acc + 2);
      };
      // x[1] = -tie is a tie too (rounds up: towards zero for negative values)
      const std::vector<int32_t> at = acc_of(tie);
      // x[0] and x[1] both on ties: compare with both nudged up
      {
        S8Runner run(net);
        double x[6] = {std::nextafter(tie, kUp), std::nextafter(-tie, kUp), 0.5 * tie, 0.0, 0.25, -0.25}, tau[2];
        int32_t acc[2];
        ASSERT_EQ(armloop_nn_rnn_s8_step(&net.m, run.state.get(), run.scratch.get(), x, tau, acc), ARMLOOP_NN_OK);
        EXPECT_EQ(at, std::vector<int32_t>(acc, acc + 2)) << cell_name(c) << " k " << kq;
      }
      {
        S8Runner run(net);
        double x[6] = {std::nextafter(tie, -kUp), std::nextafter(-tie, -kUp), 0.5 * tie, 0.0, 0.25, -0.25}, tau[2];
        int32_t acc[2];
        ASSERT_EQ(armloop_nn_rnn_s8_step(&net.m, run.state.get(), run.scratch.get(), x, tau, acc), ARMLOOP_NN_OK);
        differs_from_below += at != std::vector<int32_t>(acc, acc + 2);
      }
    }
    EXPECT_GT(differs_from_below, 10) << cell_name(c) << ": the ties should matter to the output";
  }
}

TEST(Model, S8EveryPathGivesTheSameAccumulators) {
  const std::vector<const armloop_nn_kernels*> ks = nntest::variants();
  if (ks.size() < 2) GTEST_SKIP() << "only the portable path is compiled into this build";
  Rng rng(52);
  for (armloop_nn_cell c : kCells) {
    NetS8 net(rng, c, 6, 200, 50, 2);
    std::vector<std::unique_ptr<S8Runner>> runs;
    for (size_t v = 0; v < ks.size(); ++v) runs.push_back(std::make_unique<S8Runner>(net));
    double x[6], tau[2];
    for (int t = 0; t < 1000; ++t) {
      nntest::features(t, x, 6);
      int32_t acc0[2] = {};
      for (size_t v = 0; v < ks.size(); ++v) {
        int32_t acc[2];
        ASSERT_EQ(armloop_nn_rnn_s8_step_with(ks[v], &net.m, runs[v]->state.get(), runs[v]->scratch.get(), x, tau, acc),
                  ARMLOOP_NN_OK);
        if (v == 0) {
          acc0[0] = acc[0];
          acc0[1] = acc[1];
        } else {
          ASSERT_EQ(acc[0], acc0[0]) << ks[v]->name << " " << cell_name(c) << " t " << t;
          ASSERT_EQ(acc[1], acc0[1]) << ks[v]->name << " " << cell_name(c) << " t " << t;
        }
      }
    }
    for (size_t v = 1; v < ks.size(); ++v)
      EXPECT_EQ(0, std::memcmp(runs[v]->state.get(), runs[0]->state.get(), runs[0]->state.size()));
  }
}

TEST(Model, F32StepMatchesTheFloatReference) {
  Rng rng(53);
  for (armloop_nn_cell c : kCells) {
    NetF32 net(rng, c, 6, 200, 50, 2);
    for (const armloop_nn_kernels* k : nntest::variants()) {
      F32Runner run(net);
      nntest::RefF32 ref(net);
      double x[6], tau[2];
      std::vector<double> tau_r;
      double worst = 0.0;
      for (int t = 0; t < 300; ++t) {
        nntest::features(t, x, 6);
        ASSERT_EQ(armloop_nn_rnn_f32_step_with(k, &net.m, run.state.get(), run.scratch.get(), x, tau), ARMLOOP_NN_OK);
        ref.step(x, tau_r);
        for (int j = 0; j < 2; ++j) {
          const double tol = 1e-4 * net.norm.out_std[static_cast<size_t>(j)];  // N m; y agrees to ~1e-5
          ASSERT_NEAR(tau[j], tau_r[static_cast<size_t>(j)], tol) << k->name << " " << cell_name(c) << " t " << t;
          worst = std::max(worst, std::abs(tau[j] - tau_r[static_cast<size_t>(j)]) / net.norm.out_std[static_cast<size_t>(j)]);
        }
      }
      RecordProperty(std::string(k->name) + "_" + cell_name(c) + "_worst_y_error", std::to_string(worst));
    }
  }
}

TEST(Model, ResetReturnsToTheZeroState) {
  Rng rng(54);
  for (armloop_nn_cell c : kCells) {
    NetS8 q(rng, c, 6, 64, 16, 2);
    NetF32 f(rng, c, 6, 64, 16, 2);
    S8Runner rq(q);
    F32Runner rf(f);
    auto run = [&](std::vector<int32_t>& accs, std::vector<double>& taus) {
      double x[6], tau[2];
      int32_t acc[2];
      for (int t = 0; t < 50; ++t) {
        nntest::features(t, x, 6);
        armloop_nn_rnn_s8_step(&q.m, rq.state.get(), rq.scratch.get(), x, tau, acc);
        accs.insert(accs.end(), acc, acc + 2);
        armloop_nn_rnn_f32_step(&f.m, rf.state.get(), rf.scratch.get(), x, tau);
        taus.insert(taus.end(), tau, tau + 2);
      }
    };
    std::vector<int32_t> a1, a2;
    std::vector<double> t1, t2;
    run(a1, t1);
    rq.state.fill(0x77);
    rf.state.fill(0x33);
    armloop_nn_rnn_s8_reset(&q.m, rq.state.get());
    armloop_nn_rnn_f32_reset(&f.m, rf.state.get());
    for (size_t i = 0; i < armloop_nn_rnn_s8_state_size(&q.m); ++i) ASSERT_EQ(rq.state.bytes()[i], 0);
    for (size_t i = 0; i < armloop_nn_rnn_f32_state_size(&f.m); ++i) ASSERT_EQ(rf.state.bytes()[i], 0);
    run(a2, t2);
    EXPECT_EQ(a1, a2) << cell_name(c);
    EXPECT_EQ(t1, t2) << cell_name(c);
  }
}

TEST(Model, NonFiniteInputIsRefusedAndLeavesTheStateUntouched) {
  Rng rng(55);
  const double bad_values[] = {std::nan(""), std::numeric_limits<double>::infinity(),
                               -std::numeric_limits<double>::infinity()};
  for (armloop_nn_cell c : kCells) {
    NetS8 q(rng, c, 6, 40, 10, 2);
    NetF32 f(rng, c, 6, 40, 10, 2);
    S8Runner rq(q), rq_ref(q);
    F32Runner rf(f), rf_ref(f);
    double x[6], tau[2];
    int32_t acc[2];
    for (int t = 0; t < 30; ++t) {
      nntest::features(t, x, 6);
      ASSERT_EQ(armloop_nn_rnn_s8_step(&q.m, rq.state.get(), rq.scratch.get(), x, tau, acc), ARMLOOP_NN_OK);
      ASSERT_EQ(armloop_nn_rnn_s8_step(&q.m, rq_ref.state.get(), rq_ref.scratch.get(), x, tau, acc), ARMLOOP_NN_OK);
      ASSERT_EQ(armloop_nn_rnn_f32_step(&f.m, rf.state.get(), rf.scratch.get(), x, tau), ARMLOOP_NN_OK);
      ASSERT_EQ(armloop_nn_rnn_f32_step(&f.m, rf_ref.state.get(), rf_ref.scratch.get(), x, tau), ARMLOOP_NN_OK);
      // a bad tick in between, on the first runners only
      const std::vector<unsigned char> sq(rq.state.bytes(), rq.state.bytes() + rq.state.size());
      const std::vector<unsigned char> sf(rf.state.bytes(), rf.state.bytes() + rf.state.size());
      double xb[6];
      std::memcpy(xb, x, sizeof x);
      xb[t % 6] = bad_values[t % 3];
      tau[0] = tau[1] = 99.0;
      acc[0] = acc[1] = 99;
      EXPECT_EQ(armloop_nn_rnn_s8_step(&q.m, rq.state.get(), rq.scratch.get(), xb, tau, acc), ARMLOOP_NN_BAD_INPUT);
      EXPECT_EQ(tau[0], 0.0);
      EXPECT_EQ(tau[1], 0.0);
      EXPECT_EQ(acc[0], 0);
      EXPECT_EQ(acc[1], 0);
      tau[0] = tau[1] = 99.0;
      EXPECT_EQ(armloop_nn_rnn_s8_step(&q.m, rq.state.get(), rq.scratch.get(), xb, tau, nullptr), ARMLOOP_NN_BAD_INPUT);
      EXPECT_EQ(tau[0], 0.0);
      tau[0] = tau[1] = 99.0;
      EXPECT_EQ(armloop_nn_rnn_f32_step(&f.m, rf.state.get(), rf.scratch.get(), xb, tau), ARMLOOP_NN_BAD_INPUT);
      EXPECT_EQ(tau[0], 0.0);
      EXPECT_EQ(tau[1], 0.0);
      ASSERT_EQ(0, std::memcmp(sq.data(), rq.state.bytes(), sq.size())) << cell_name(c) << " t " << t;
      ASSERT_EQ(0, std::memcmp(sf.data(), rf.state.bytes(), sf.size())) << cell_name(c) << " t " << t;
    }
    // the bad ticks left no trace: both runners hold the same state
    EXPECT_EQ(0, std::memcmp(rq.state.bytes(), rq_ref.state.bytes(), rq.state.size()));
    EXPECT_EQ(0, std::memcmp(rf.state.bytes(), rf_ref.state.bytes(), rf.state.size()));
  }
}

TEST(Model, FiniteInputThatNormalisesToInfinityIsRefused) {
  Rng rng(56);
  for (armloop_nn_cell c : kCells) {
    NetS8 q(rng, c, 6, 16, 4, 2);
    NetF32 f(rng, c, 6, 16, 4, 2);
    S8Runner rq(q);
    F32Runner rf(f);
    double x[6] = {0, 0, 0, 0, 0, 0}, tau[2];
    x[3] = std::numeric_limits<double>::max();  // (x - mean) * inv_std overflows when inv_std > 1
    q.norm.in_inv_std[3] = 4.0;
    f.norm.in_inv_std[3] = 4.0;
    EXPECT_EQ(armloop_nn_rnn_s8_step(&q.m, rq.state.get(), rq.scratch.get(), x, tau, nullptr), ARMLOOP_NN_BAD_INPUT);
    EXPECT_EQ(armloop_nn_rnn_f32_step(&f.m, rf.state.get(), rf.scratch.get(), x, tau), ARMLOOP_NN_BAD_INPUT);
    // f32 only: finite in double, but beyond float
    f.norm.in_inv_std[3] = 1.0;
    x[3] = 1e39;
    EXPECT_EQ(armloop_nn_rnn_f32_step(&f.m, rf.state.get(), rf.scratch.get(), x, tau), ARMLOOP_NN_BAD_INPUT);
    // s8: a huge but finite z simply saturates x_q
    q.norm.in_inv_std[3] = 1.0;
    EXPECT_EQ(armloop_nn_rnn_s8_step(&q.m, rq.state.get(), rq.scratch.get(), x, tau, nullptr), ARMLOOP_NN_OK);
  }
}

TEST(Model, StepNeverAllocates) {
  Rng rng(57);
  for (armloop_nn_cell c : kCells) {
    NetS8 q(rng, c, 6, 200, 50, 2);
    NetF32 f(rng, c, 6, 200, 50, 2);
    S8Runner rq(q);
    F32Runner rf(f);
    double x[6], tau[2];
    int32_t acc[2];
    armloop::testing::MallocGuard guard;
    for (int t = 0; t < 200; ++t) {
      nntest::features(t, x, 6);
      if (t == 100) x[2] = std::nan("");
      (void)armloop_nn_rnn_s8_step(&q.m, rq.state.get(), rq.scratch.get(), x, tau, acc);
      (void)armloop_nn_rnn_f32_step(&f.m, rf.state.get(), rf.scratch.get(), x, tau);
      if (t == 150) {
        armloop_nn_rnn_s8_reset(&q.m, rq.state.get());
        armloop_nn_rnn_f32_reset(&f.m, rf.state.get());
      }
    }
    EXPECT_EQ(guard.allocations(), 0u) << cell_name(c);
  }
}

TEST(Model, StateAndBufferSizesAreAligned) {
  Rng rng(58);
  for (armloop_nn_cell c : kCells) {
    NetS8 q(rng, c, 7, 13, 5, 3);
    NetF32 f(rng, c, 7, 13, 5, 3);
    for (size_t b : {armloop_nn_rnn_s8_state_size(&q.m), armloop_nn_rnn_s8_buffer_size(&q.m),
                     armloop_nn_rnn_f32_state_size(&f.m), armloop_nn_rnn_f32_buffer_size(&f.m)}) {
      EXPECT_GT(b, 0u);
      EXPECT_EQ(b % ARMLOOP_NN_ALIGNMENT, 0u);
    }
  }
}

}  // namespace
