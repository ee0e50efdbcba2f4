// Publishes the arm's ground truth as armloop_msgs::sim_truth_t on channel
// ARMLOOP_SIM_TRUTH. Each message describes the arm *after* a step: `step`
// counts the steps simulated so far, q/dq are the state now and the torques
// those of the step just taken (the message's own field comments).
//
// LCM is optional for the simulator: when it cannot be created (no multicast
// route, bad URL) open() warns on stderr and returns nullptr, and the run goes
// on without it. publish() runs in the sim loop: one message reused, no
// allocation of our own (liblcm encodes into its own buffer), one sendto().
#pragma once

#include <memory>
#include <string>

#include "armloop/sim/truth_sample.hpp"

namespace armloop::sim {

class TruthPublisher {
 public:
  static constexpr const char* kChannel = "ARMLOOP_SIM_TRUTH";

  // Set-up: nullptr (after a warning) when LCM cannot be created.
  static std::unique_ptr<TruthPublisher> open(const std::string& lcm_url);
  ~TruthPublisher();
  TruthPublisher(const TruthPublisher&) = delete;
  TruthPublisher& operator=(const TruthPublisher&) = delete;

  // Returns false when LCM refused the message.
  bool publish(const TruthSample& after_step) noexcept;

 private:
  struct Impl;
  explicit TruthPublisher(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace armloop::sim
