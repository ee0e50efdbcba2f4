// The committed model headers of the two-link arm (firmware/models/
// twolink_{lstm,gru}_{f32,s8}.h, written by the exporter; trained ones
// replace untrained ones under the same symbols), by cell and precision.
// Set-up only.
#pragma once

#include <memory>
#include <string>

#include "armloop/learned/rnn_net.hpp"
#include "armloop_nn/armloop_nn.h"

namespace armloop::learned {

enum class Cell { kLstm, kGru };
enum class Precision { kF32, kS8 };

const char* to_string(Cell cell) noexcept;       // "lstm", "gru"
const char* to_string(Precision p) noexcept;     // "f32", "s8"
// "f32" | "s8"; throws std::invalid_argument naming the value and the choices.
Precision parse_precision(const std::string& text);

const armloop_nn_rnn_f32_model& f32_model(Cell cell) noexcept;
const armloop_nn_rnn_s8_model& s8_model(Cell cell) noexcept;
// Whether the committed header of (cell, precision) holds a trained net
// (its <NAME>_TRAINED macro); untrained ones are for the mechanics only.
bool is_trained(Cell cell, Precision precision) noexcept;

// A net over the committed model of (cell, precision); throws
// std::invalid_argument when that model does not validate.
std::unique_ptr<LearnedNet> make_net(Cell cell, Precision precision);

}  // namespace armloop::learned
