// A network that guesses joint angles for a target position, the IK's seed.
// The networks are the C99 NN runtime's feed-forward IK seeds
// (armloop_nn_ik_seed_{f32,s8}_run, armloop_nn.h) compiled from the committed
// model headers firmware/models/tsai7_ik_{f32,s8}.h; only
// src/ik_seed_registry.cpp includes those. A build without them has no nets:
// find_seed_net() returns nullptr and the solver starts from its home pose.
#pragma once

#include <cstddef>
#include <string_view>

namespace armloop::ik {

enum class SeedKind { kNone, kNetF32, kNetS8 };

struct SeedNet {
  const char* name = "";          // e.g. "tsai7_ik_f32"
  int n_joints = 0;
  std::size_t scratch_bytes = 0;  // caller-owned scratch of run(), 64-byte aligned
  const void* model = nullptr;    // the runtime's model struct
  // Real-time (no allocation, no locks): target (m) -> q_rad[n_joints].
  // false when the runtime refused; q_rad is then unspecified.
  bool (*run)(const void* model, void* scratch, const float target_m[3], float* q_rad) noexcept = nullptr;
};

// Set-up: the net of `arm` ("tsai7") in `kind`'s precision, or nullptr when
// this build has none (kNone, unknown arm, model header not committed yet,
// or the header fails the runtime's validation).
const SeedNet* find_seed_net(std::string_view arm, SeedKind kind) noexcept;

// "none", "net" (f32), "net-s8" -> kind; false for anything else.
bool parse_seed_kind(std::string_view text, SeedKind& kind) noexcept;

}  // namespace armloop::ik
