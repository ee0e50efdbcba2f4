#include "armloop/learned/rnn_net.hpp"

#include <stdexcept>

namespace armloop::learned {
namespace {

const char* status_text(armloop_nn_status status) {
  switch (status) {
    case ARMLOOP_NN_OK: return "ok";
    case ARMLOOP_NN_BAD_INPUT: return "bad input";
    case ARMLOOP_NN_BAD_MODEL: return "bad model (shapes or pointers inconsistent)";
  }
  return "unknown status";
}

std::string name_of(const char* name) { return name != nullptr ? name : "(unnamed model)"; }

// Checks what both precisions share; throws naming the model.
template <class Model>
void check_model(const Model& model, const std::string& name, const char* precision,
                 armloop_nn_status validation) {
  const std::string what = "learned net '" + name + "' (" + precision + "): ";
  if (validation != ARMLOOP_NN_OK) {
    throw std::invalid_argument(what + "armloop_nn_rnn_" + precision + "_validate: " +
                                status_text(validation));
  }
  if (model.input_size != 3 * kJoints || model.output_size != kJoints) {
    throw std::invalid_argument(what + "expected " + std::to_string(3 * kJoints) + " inputs (q, dq, qdd) and " +
                                std::to_string(kJoints) + " outputs (tau) for the two-link arm, got " +
                                std::to_string(model.input_size) + " and " +
                                std::to_string(model.output_size));
  }
}

// The runtime's input vector, in docs/nn_runtime.md's order.
void features(const Vec2& q, const Vec2& dq, const Vec2& ddq, double (&x)[3 * kJoints]) noexcept {
  for (int j = 0; j < kJoints; ++j) {
    x[j] = q(j);
    x[kJoints + j] = dq(j);
    x[2 * kJoints + j] = ddq(j);
  }
}

}  // namespace

RnnF32Net::RnnF32Net(const armloop_nn_rnn_f32_model& model) : model_(model), name_(name_of(model.name)) {
  check_model(model, name_, "f32", armloop_nn_rnn_f32_validate(&model));
  state_ = AlignedBuffer(armloop_nn_rnn_f32_state_size(&model));
  scratch_ = AlignedBuffer(armloop_nn_rnn_f32_buffer_size(&model));
  reset();
}

void RnnF32Net::reset() noexcept { armloop_nn_rnn_f32_reset(&model_, state_.data()); }

bool RnnF32Net::step(const Vec2& q, const Vec2& dq, const Vec2& ddq, Vec2& tau) noexcept {
  double x[3 * kJoints];
  double y[kJoints] = {};
  features(q, dq, ddq, x);
  const armloop_nn_status status = armloop_nn_rnn_f32_step(&model_, state_.data(), scratch_.data(), x, y);
  tau = Vec2(y[0], y[1]);
  return status == ARMLOOP_NN_OK;
}

RnnS8Net::RnnS8Net(const armloop_nn_rnn_s8_model& model) : model_(model), name_(name_of(model.name)) {
  check_model(model, name_, "s8", armloop_nn_rnn_s8_validate(&model));
  state_ = AlignedBuffer(armloop_nn_rnn_s8_state_size(&model));
  scratch_ = AlignedBuffer(armloop_nn_rnn_s8_buffer_size(&model));
  reset();
}

void RnnS8Net::reset() noexcept { armloop_nn_rnn_s8_reset(&model_, state_.data()); }

bool RnnS8Net::step(const Vec2& q, const Vec2& dq, const Vec2& ddq, Vec2& tau) noexcept {
  double x[3 * kJoints];
  double y[kJoints] = {};
  features(q, dq, ddq, x);
  const armloop_nn_status status =
      armloop_nn_rnn_s8_step(&model_, state_.data(), scratch_.data(), x, y, nullptr);
  tau = Vec2(y[0], y[1]);
  return status == ARMLOOP_NN_OK;
}

}  // namespace armloop::learned
