// One record per tick, copied from the loop to the publisher thread through
// an SpscQueue. Plain data only: the loop fills it without allocating.
#pragma once

#include <array>
#include <cstdint>

namespace armloop::app {

template <int N>
struct TelemetryRecord {
  int64_t tick = 0;
  int64_t monotonic_ns = 0;   // CLOCK_MONOTONIC at the start of the tick
  uint32_t sync_step = 0;     // lockstep: the Sim_Sync step this tick answered
  double t_s = 0.0;           // trajectory time (s)
  std::array<double, N> q{}, dq{};          // measured (rad, rad/s)
  std::array<double, N> q_desired{}, dq_desired{};
  std::array<double, N> tau{};              // sent (N m, joint side)
  std::array<double, N> sliding{};          // S (rad/s)
  std::array<double, N> tau_nn{};           // the learned net's output (N m), zeros if none ran
  uint32_t faults = 0;
  uint32_t warnings = 0;
  uint8_t nn_fallback = 0;                  // 1: this tick's torque is the ASMC fallback's
  int8_t mode = 0;
  int8_t controller = 0;
  uint8_t saturated_mask = 0;               // bit j: joint j's torque was clipped
  // Per-section compute time of this tick (ns): bus receive + decode,
  // control step, encode + bus send; compute_ns is their sum. nn_ns is the
  // learned net's step inside control_ns (0 when no net ran).
  uint32_t rx_ns = 0, control_ns = 0, tx_ns = 0, compute_ns = 0, nn_ns = 0;
  int64_t deadline_misses = 0;              // so far
  uint64_t rx_bad = 0;                      // malformed frames so far (bus + protocol)
};

}  // namespace armloop::app
