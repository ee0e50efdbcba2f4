#include "armloop/app/firmware_nets.hpp"

namespace armloop::app {

FirmwareNets::FirmwareNets(learned::Precision precision)
    : lstm_(learned::make_net(learned::Cell::kLstm, precision)),
      gru_(learned::make_net(learned::Cell::kGru, precision)),
      trained_(learned::is_trained(learned::Cell::kLstm, precision) &&
               learned::is_trained(learned::Cell::kGru, precision)),
      timed_lstm_(*lstm_, timer_),
      timed_gru_(*gru_, timer_) {}

std::string FirmwareNets::describe() const { return lstm_->name() + ", " + gru_->name(); }

}  // namespace armloop::app
