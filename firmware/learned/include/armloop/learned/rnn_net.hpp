// The NN runtime's whole recurrent networks (armloop_nn_rnn_{f32,s8}_model:
// LSTM or GRU -> FC -> head, docs/nn_runtime.md) as the core's
// InverseDynamicsNet<2>: x = [q1, q2, dq1, dq2, qdd1, qdd2] in, tau (N m) out.
//
// Set-up (constructor): validates the model (armloop_nn_rnn_*_validate and
// the two-link shapes: 6 inputs, 2 outputs), allocates state and scratch
// once, 64-byte aligned, at the sizes the runtime asks for, and resets the
// state; throws std::invalid_argument naming the model and the cause.
// reset() and step() are real-time: noexcept, no allocation, no system
// calls; they only call into the runtime, which has the same rules.
#pragma once

#include <string>

#include "armloop/core/learned_dynamics.hpp"
#include "armloop/core/types.hpp"
#include "armloop/learned/aligned_buffer.hpp"
#include "armloop_nn/armloop_nn.h"

namespace armloop::learned {

inline constexpr int kJoints = 2;

// A learned net the app owns (the core only points at its base).
class LearnedNet : public InverseDynamicsNet<kJoints> {
 public:
  virtual ~LearnedNet() = default;
  // "twolink_lstm_f32" etc.: the model's name, the prefix of its header's symbols.
  virtual const std::string& name() const noexcept = 0;
};

class RnnF32Net final : public LearnedNet {
 public:
  // `model` must outlive the net (the committed headers are static).
  explicit RnnF32Net(const armloop_nn_rnn_f32_model& model);
  void reset() noexcept override;
  bool step(const Vec2& q, const Vec2& dq, const Vec2& ddq, Vec2& tau) noexcept override;
  const std::string& name() const noexcept override { return name_; }
  const AlignedBuffer& state() const noexcept { return state_; }

 private:
  const armloop_nn_rnn_f32_model& model_;
  std::string name_;
  AlignedBuffer state_, scratch_;
};

class RnnS8Net final : public LearnedNet {
 public:
  explicit RnnS8Net(const armloop_nn_rnn_s8_model& model);
  void reset() noexcept override;
  bool step(const Vec2& q, const Vec2& dq, const Vec2& ddq, Vec2& tau) noexcept override;
  const std::string& name() const noexcept override { return name_; }
  const AlignedBuffer& state() const noexcept { return state_; }

 private:
  const armloop_nn_rnn_s8_model& model_;
  std::string name_;
  AlignedBuffer state_, scratch_;
};

}  // namespace armloop::learned
