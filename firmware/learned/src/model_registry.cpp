// The one translation unit that includes the committed model headers: each
// defines `static const` arrays and one armloop_nn_rnn_{f32,s8}_model named
// after its file, so including them anywhere else would copy the weights.
#include "armloop/learned/model_registry.hpp"

#include <stdexcept>

#include "twolink_gru_f32.h"
#include "twolink_gru_s8.h"
#include "twolink_lstm_f32.h"
#include "twolink_lstm_s8.h"

// Headers from before the exporter wrote <NAME>_TRAINED count as untrained.
#ifndef TWOLINK_LSTM_F32_TRAINED
#define TWOLINK_LSTM_F32_TRAINED 0
#endif
#ifndef TWOLINK_LSTM_S8_TRAINED
#define TWOLINK_LSTM_S8_TRAINED 0
#endif
#ifndef TWOLINK_GRU_F32_TRAINED
#define TWOLINK_GRU_F32_TRAINED 0
#endif
#ifndef TWOLINK_GRU_S8_TRAINED
#define TWOLINK_GRU_S8_TRAINED 0
#endif

namespace armloop::learned {

const char* to_string(Cell cell) noexcept { return cell == Cell::kLstm ? "lstm" : "gru"; }
const char* to_string(Precision p) noexcept { return p == Precision::kF32 ? "f32" : "s8"; }

Precision parse_precision(const std::string& text) {
  if (text == "f32") return Precision::kF32;
  if (text == "s8") return Precision::kS8;
  throw std::invalid_argument("--precision: expected f32 or s8, got '" + text + "'");
}

const armloop_nn_rnn_f32_model& f32_model(Cell cell) noexcept {
  return cell == Cell::kLstm ? twolink_lstm_f32_model : twolink_gru_f32_model;
}

const armloop_nn_rnn_s8_model& s8_model(Cell cell) noexcept {
  return cell == Cell::kLstm ? twolink_lstm_s8_model : twolink_gru_s8_model;
}

bool is_trained(Cell cell, Precision precision) noexcept {
  if (cell == Cell::kLstm) {
    return precision == Precision::kF32 ? TWOLINK_LSTM_F32_TRAINED != 0 : TWOLINK_LSTM_S8_TRAINED != 0;
  }
  return precision == Precision::kF32 ? TWOLINK_GRU_F32_TRAINED != 0 : TWOLINK_GRU_S8_TRAINED != 0;
}

std::unique_ptr<LearnedNet> make_net(Cell cell, Precision precision) {
  if (precision == Precision::kF32) return std::make_unique<RnnF32Net>(f32_model(cell));
  return std::make_unique<RnnS8Net>(s8_model(cell));
}

}  // namespace armloop::learned
