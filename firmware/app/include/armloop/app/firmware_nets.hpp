// The learned nets the firmware offers its controllers: both cells (LSTM,
// GRU) of the committed models at one precision, each behind a TimedNet so
// the loop can time the NN step of every tick. The workspace points at the
// TimedNets (so an operator may switch between the learned controllers over
// LCM); this object owns everything and must outlive the loop.
//
// Set-up only: throws std::invalid_argument naming the model when one does
// not validate.
#pragma once

#include <memory>
#include <string>

#include "armloop/app/timed_net.hpp"
#include "armloop/core/learned_dynamics.hpp"
#include "armloop/learned/model_registry.hpp"

namespace armloop::app {

class FirmwareNets {
 public:
  explicit FirmwareNets(learned::Precision precision);
  FirmwareNets(const FirmwareNets&) = delete;
  FirmwareNets& operator=(const FirmwareNets&) = delete;

  LearnedNets<learned::kJoints> nets() noexcept { return {&timed_lstm_, &timed_gru_}; }
  NetStepTimer* timer() noexcept { return &timer_; }
  // "twolink_lstm_f32, twolink_gru_f32"
  std::string describe() const;
  // Both committed models at this precision are trained ones.
  bool trained() const noexcept { return trained_; }

 private:
  std::unique_ptr<learned::LearnedNet> lstm_, gru_;
  bool trained_;
  NetStepTimer timer_;
  TimedNet<learned::kJoints> timed_lstm_, timed_gru_;
};

}  // namespace armloop::app
