// Definition of init_workspace<N> (declared in armloop/core/controller.hpp).
// Set-up only. The core library instantiates N = 2; include this for other N.
#pragma once

#include <stdexcept>
#include <string>

#include "armloop/core/controller.hpp"

namespace armloop {

template <int N>
void init_workspace(ControllerWorkspace<N>& ws, const Trajectory<N>* const* trajectories,
                    int count, const Vec<N>& q_now, const LearnedNets<N>& nets,
                    ControllerKind controller) {
  if (count < 0 || count > kMaxTrajectories) {
    throw std::invalid_argument("init_workspace: " + std::to_string(count) +
                                " trajectories; the workspace holds 0 to " +
                                std::to_string(kMaxTrajectories));
  }
  if (count > 0 && trajectories == nullptr) {
    throw std::invalid_argument("init_workspace: trajectory array is null but count is " +
                                std::to_string(count));
  }
  for (int i = 0; i < count; ++i) {
    if (trajectories[i] == nullptr) {
      throw std::invalid_argument("init_workspace: trajectory " + std::to_string(i) + " is null");
    }
  }
  if (!all_finite(q_now)) throw std::invalid_argument("init_workspace: q_now is not finite");
  if (!is_controller_kind(static_cast<int>(controller))) {
    throw std::invalid_argument("init_workspace: unknown controller " +
                                std::to_string(static_cast<int>(controller)));
  }
  if (uses_net(controller) && net_of(nets, controller) == nullptr) {
    throw std::invalid_argument("init_workspace: controller " +
                                std::to_string(static_cast<int>(controller)) +
                                " runs a learned net, but none was given for its cell");
  }

  ws = ControllerWorkspace<N>{};
  for (int i = 0; i < count; ++i) ws.trajectories[i] = trajectories[i];
  ws.num_trajectories = count;
  ws.nets = nets;
  if (nets.lstm != nullptr) nets.lstm->reset();
  if (nets.gru != nullptr) nets.gru->reset();
  ws.controller = controller;
  ws.mode = LoopMode::kHold;
  ws.hold_q = q_now;
}

}  // namespace armloop
