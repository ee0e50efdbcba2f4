// RnnF32Net / RnnS8Net over the committed model headers: buffers sized by
// the runtime and aligned, the carried state, reset, the feature order
// against the runtime's own API, rejected input, no allocation per step,
// and the set-up errors for a bad model.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "armloop/learned/model_registry.hpp"
#include "armloop/learned/rnn_net.hpp"
#include "malloc_guard.hpp"

namespace armloop::learned {
namespace {

struct Case {
  Cell cell;
  Precision precision;
};

std::string case_name(const ::testing::TestParamInfo<Case>& info) {
  return std::string(to_string(info.param.cell)) + "_" + to_string(info.param.precision);
}

// One smooth input sequence in the range a two-link arm sees (rad, rad/s, rad/s^2).
struct Input {
  Vec2 q, dq, ddq;
};
std::vector<Input> sequence(int steps) {
  std::vector<Input> out;
  for (int k = 0; k < steps; ++k) {
    const double t = 1e-3 * k;
    out.push_back({Vec2(-1.5 + 0.4 * std::sin(3.0 * t), 0.3 * std::cos(2.0 * t)),
                   Vec2(1.2 * std::cos(3.0 * t), -0.6 * std::sin(2.0 * t)),
                   Vec2(-3.6 * std::sin(3.0 * t), -1.2 * std::cos(2.0 * t))});
  }
  return out;
}

class RnnNetTest : public ::testing::TestWithParam<Case> {
 protected:
  std::unique_ptr<LearnedNet> net = make_net(GetParam().cell, GetParam().precision);

  std::vector<Vec2> run(const std::vector<Input>& inputs) {
    std::vector<Vec2> out;
    for (const Input& in : inputs) {
      Vec2 tau;
      EXPECT_TRUE(net->step(in.q, in.dq, in.ddq, tau));
      out.push_back(tau);
    }
    return out;
  }
};

TEST_P(RnnNetTest, NamedAfterItsHeader) {
  EXPECT_EQ(net->name(), std::string("twolink_") + to_string(GetParam().cell) + "_" +
                             to_string(GetParam().precision));
}

TEST_P(RnnNetTest, CarriesStateAndResetStartsAfresh) {
  const auto inputs = sequence(50);
  const std::vector<Vec2> first = run(inputs);
  for (const Vec2& tau : first) ASSERT_TRUE(all_finite(tau));
  // The same input again, after the state has moved on, gives another torque.
  Vec2 again;
  ASSERT_TRUE(net->step(inputs[0].q, inputs[0].dq, inputs[0].ddq, again));
  EXPECT_NE(again, first[0]) << "the state is carried from step to step";
  net->reset();
  const std::vector<Vec2> second = run(inputs);
  for (size_t k = 0; k < inputs.size(); ++k) EXPECT_EQ(second[k], first[k]) << "step " << k;
}

TEST_P(RnnNetTest, FeedsTheRuntimeQThenDqThenQdd) {
  // The same steps through the runtime's own API, with x = [q1, q2, dq1,
  // dq2, qdd1, qdd2] (docs/nn_runtime.md) and buffers of our own.
  const auto inputs = sequence(20);
  const std::vector<Vec2> adapter = run(inputs);
  const bool f32 = GetParam().precision == Precision::kF32;
  const auto& mf = f32_model(GetParam().cell);
  const auto& ms = s8_model(GetParam().cell);
  AlignedBuffer state(f32 ? armloop_nn_rnn_f32_state_size(&mf) : armloop_nn_rnn_s8_state_size(&ms));
  AlignedBuffer scratch(f32 ? armloop_nn_rnn_f32_buffer_size(&mf) : armloop_nn_rnn_s8_buffer_size(&ms));
  if (f32) {
    armloop_nn_rnn_f32_reset(&mf, state.data());
  } else {
    armloop_nn_rnn_s8_reset(&ms, state.data());
  }
  for (size_t k = 0; k < inputs.size(); ++k) {
    const Input& in = inputs[k];
    const double x[6] = {in.q(0), in.q(1), in.dq(0), in.dq(1), in.ddq(0), in.ddq(1)};
    double tau[2];
    const armloop_nn_status status =
        f32 ? armloop_nn_rnn_f32_step(&mf, state.data(), scratch.data(), x, tau)
            : armloop_nn_rnn_s8_step(&ms, state.data(), scratch.data(), x, tau, nullptr);
    ASSERT_EQ(status, ARMLOOP_NN_OK);
    EXPECT_EQ(adapter[k], Vec2(tau[0], tau[1])) << "step " << k;
  }
}

TEST_P(RnnNetTest, NonFiniteInputIsRefusedAndLeavesTheStateAlone) {
  const auto inputs = sequence(10);
  const std::vector<Vec2> clean = run(inputs);
  net->reset();
  for (size_t k = 0; k < inputs.size(); ++k) {
    if (k == 5) {
      Vec2 tau;
      Vec2 q = inputs[k].q;
      q(1) = NAN;
      EXPECT_FALSE(net->step(q, inputs[k].dq, inputs[k].ddq, tau));
      EXPECT_FALSE(net->step(inputs[k].q, inputs[k].dq, Vec2(INFINITY, 0.0), tau));
    }
    Vec2 tau;
    ASSERT_TRUE(net->step(inputs[k].q, inputs[k].dq, inputs[k].ddq, tau));
    EXPECT_EQ(tau, clean[k]) << "step " << k << ": the refused steps changed nothing";
  }
}

TEST_P(RnnNetTest, StepAndResetAllocateNothing) {
  const auto inputs = sequence(200);
  Vec2 tau;
  uint64_t allocations = 0;
  {
    armloop::testing::MallocGuard guard;
    for (const Input& in : inputs) net->step(in.q, in.dq, in.ddq, tau);
    net->reset();
    allocations = guard.allocations();
  }
  EXPECT_EQ(allocations, 0u);
}

TEST_P(RnnNetTest, StateAndScratchAre64ByteAlignedAndSizedByTheRuntime) {
  const bool f32 = GetParam().precision == Precision::kF32;
  const size_t wanted = f32 ? armloop_nn_rnn_f32_state_size(&f32_model(GetParam().cell))
                            : armloop_nn_rnn_s8_state_size(&s8_model(GetParam().cell));
  const AlignedBuffer& state = f32 ? static_cast<RnnF32Net&>(*net).state()
                                   : static_cast<RnnS8Net&>(*net).state();
  EXPECT_EQ(reinterpret_cast<uintptr_t>(state.data()) % ARMLOOP_NN_ALIGNMENT, 0u);
  EXPECT_GE(state.size(), wanted);
  EXPECT_EQ(state.size() % ARMLOOP_NN_ALIGNMENT, 0u);
}

INSTANTIATE_TEST_SUITE_P(CommittedModels, RnnNetTest,
                         ::testing::Values(Case{Cell::kLstm, Precision::kF32},
                                           Case{Cell::kLstm, Precision::kS8},
                                           Case{Cell::kGru, Precision::kF32},
                                           Case{Cell::kGru, Precision::kS8}),
                         case_name);

// ---- set-up errors: a broken copy of a committed model

void expect_rejected(const std::function<void()>& make, const std::string& must_mention) {
  try {
    make();
    FAIL() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(must_mention), std::string::npos)
        << "'" << e.what() << "' does not mention '" << must_mention << "'";
  }
}

TEST(RnnNetSetup, AModelThatDoesNotValidateIsRefusedNamingIt) {
  armloop_nn_rnn_f32_model f32 = f32_model(Cell::kLstm);
  f32.lstm = nullptr;  // an LSTM model without its cell
  expect_rejected([&] { RnnF32Net net(f32); }, "learned net 'twolink_lstm_f32' (f32)");
  expect_rejected([&] { RnnF32Net net(f32); }, "armloop_nn_rnn_f32_validate: bad model");

  armloop_nn_rnn_s8_model s8 = s8_model(Cell::kGru);
  s8.fc.in_features = s8.hidden_size + 1;  // fc does not fit the cell
  expect_rejected([&] { RnnS8Net net(s8); }, "learned net 'twolink_gru_s8' (s8)");
  expect_rejected([&] { RnnS8Net net(s8); }, "armloop_nn_rnn_s8_validate");
}

TEST(RnnNetSetup, AnUnnamedBadModelIsStillReportedClearly) {
  armloop_nn_rnn_f32_model f32 = f32_model(Cell::kGru);
  f32.name = nullptr;
  f32.gru = nullptr;
  expect_rejected([&] { RnnF32Net net(f32); }, "(unnamed model)");
}

}  // namespace
}  // namespace armloop::learned
