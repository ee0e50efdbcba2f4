// armloop_nn_replay: streams feature rows through a committed model, the
// way the firmware does (one step per row, state carried from a reset), and
// prints the torques. Used by `armloop report table2 --dataset` to measure
// the shipped headers' torque prediction on held-out data, with no torch.
//
//   armloop_nn_replay --model lstm|gru --precision f32|s8 < rows
//
// stdin: whitespace-separated rows q1 q2 dq1 dq2 qdd1 qdd2 (rad, rad/s,
// rad/s^2); a line "reset" resets the state (a new trajectory).
// stdout: one row tau1 tau2 (N m) per input row, "nan nan" when the step
// refused the input. Exit 2 on bad flags or a malformed row.
#include <cstdio>
#include <cstring>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <string>

#include "armloop/learned/model_registry.hpp"

namespace {

armloop::learned::Cell parse_cell(const std::string& text) {
  if (text == "lstm") return armloop::learned::Cell::kLstm;
  if (text == "gru") return armloop::learned::Cell::kGru;
  throw std::invalid_argument("--model: expected lstm or gru, got '" + text + "'");
}

}  // namespace

int main(int argc, char** argv) {
  std::string model = "lstm", precision = "f32";
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if ((arg == "--model" || arg == "--precision") && i + 1 < argc) {
      (arg == "--model" ? model : precision) = argv[++i];
    } else {
      std::fprintf(stderr, "usage: armloop_nn_replay --model lstm|gru --precision f32|s8 < rows\n");
      return 2;
    }
  }
  try {
    auto net = armloop::learned::make_net(parse_cell(model), armloop::learned::parse_precision(precision));
    net->reset();
    std::string line;
    long row = 0;
    std::ios::sync_with_stdio(false);
    while (std::getline(std::cin, line)) {
      ++row;
      if (line == "reset") {
        net->reset();
        continue;
      }
      std::istringstream in(line);
      double x[6];
      for (double& v : x) {
        if (!(in >> v)) {
          std::fprintf(stderr, "armloop_nn_replay: row %ld: expected 6 numbers\n", row);
          return 2;
        }
      }
      const armloop::Vec2 q(x[0], x[1]), dq(x[2], x[3]), ddq(x[4], x[5]);
      armloop::Vec2 tau;
      if (net->step(q, dq, ddq, tau)) {
        std::printf("%.17g %.17g\n", tau(0), tau(1));
      } else {
        std::printf("nan nan\n");
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "armloop_nn_replay: %s\n", e.what());
    return 2;
  }
  return 0;
}
