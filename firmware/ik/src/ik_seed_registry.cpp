// The one translation unit that includes the committed IK seed model headers
// (firmware/models/tsai7_ik_{f32,s8}.h, written by `armloop ik-seed`). A
// header that is not there (yet) leaves its net out: CMake says which exist
// (ik_seed_config.h, generated), so the tree always builds and
// find_seed_net() answers nullptr for a missing one.
#include "armloop/ik/seed.hpp"
#include "ik_seed_config.h"

#include <cstddef>

#if ARMLOOP_IK_HAVE_TSAI7_F32
#include "tsai7_ik_f32.h"
#endif
#if ARMLOOP_IK_HAVE_TSAI7_S8
#include "tsai7_ik_s8.h"
#endif

namespace armloop::ik {
namespace {

// One SeedNet per (model struct, runtime entry points): the f32 and s8 nets
// differ only in the C functions they call. Built on first use (the model is
// validated once, at set-up); nullptr when the header fails validation.
template <typename Model, armloop_nn_status (*Validate)(const Model*), std::size_t (*BufferSize)(const Model*),
          armloop_nn_status (*Run)(const Model*, void*, const float*, float*)>
struct NetOf {
  static bool run(const void* model, void* scratch, const float target_m[3], float* q_rad) noexcept {
    return Run(static_cast<const Model*>(model), scratch, target_m, q_rad) == ARMLOOP_NN_OK;
  }
  static const SeedNet* get(const char* name, const Model& model) noexcept {
    static const SeedNet net = [&] {
      SeedNet n;
      n.name = name;
      n.n_joints = model.n_joints;
      n.scratch_bytes = BufferSize(&model);
      n.model = &model;
      n.run = Validate(&model) == ARMLOOP_NN_OK ? &run : nullptr;
      return n;
    }();
    return net.run != nullptr ? &net : nullptr;
  }
};

#if ARMLOOP_IK_HAVE_TSAI7_F32
const SeedNet* tsai7_f32() noexcept {
  using Net = NetOf<armloop_nn_ik_seed_f32_model, armloop_nn_ik_seed_f32_validate, armloop_nn_ik_seed_f32_buffer_size,
                    armloop_nn_ik_seed_f32_run>;
  return Net::get("tsai7_ik_f32", tsai7_ik_f32_model);
}
#else
const SeedNet* tsai7_f32() noexcept { return nullptr; }
#endif

#if ARMLOOP_IK_HAVE_TSAI7_S8
const SeedNet* tsai7_s8() noexcept {
  using Net = NetOf<armloop_nn_ik_seed_s8_model, armloop_nn_ik_seed_s8_validate, armloop_nn_ik_seed_s8_buffer_size,
                    armloop_nn_ik_seed_s8_run>;
  return Net::get("tsai7_ik_s8", tsai7_ik_s8_model);
}
#else
const SeedNet* tsai7_s8() noexcept { return nullptr; }
#endif

}  // namespace

const SeedNet* find_seed_net(std::string_view arm, SeedKind kind) noexcept {
  if (arm != "tsai7") return nullptr;
  switch (kind) {
    case SeedKind::kNetF32: return tsai7_f32();
    case SeedKind::kNetS8: return tsai7_s8();
    case SeedKind::kNone: return nullptr;
  }
  return nullptr;
}

bool parse_seed_kind(std::string_view text, SeedKind& kind) noexcept {
  if (text == "none") kind = SeedKind::kNone;
  else if (text == "net" || text == "net-f32") kind = SeedKind::kNetF32;
  else if (text == "net-s8") kind = SeedKind::kNetS8;
  else return false;
  return true;
}

}  // namespace armloop::ik
