// The solver's instantiations for the two arms the project runs (N = 7 for
// tsai7, N = 2 for the control loop's planar arm) and the named models.
#include "armloop/ik/impl/solve.hpp"

namespace armloop::ik {

const char* to_string(IkStatus status) noexcept {
  switch (status) {
    case IkStatus::kConverged: return "converged";
    case IkStatus::kNotConverged: return "not_converged";
    case IkStatus::kUnreachable: return "unreachable";
    case IkStatus::kInvalidInput: return "invalid_input";
  }
  return "unknown";
}

IkModel<7> make_tsai7_model(SeedKind seed, const IkOptions& options) {
  return make_model<7>(to_axis_chain<7>(tsai7_dh()), tsai7_limits(), options, find_seed_net("tsai7", seed));
}

IkModel<2> make_twolink_model(const IkOptions& options) {
  return make_model<2>(to_axis_chain<2>(twolink_dh()), twolink_limits(), options, nullptr);
}

#define ARMLOOP_IK_INSTANTIATE(N)                                                                        \
  template IkModel<N> make_model<N>(const AxisChain<N>&, const JointLimits<N>&, const IkOptions&,        \
                                    const SeedNet*);                                                     \
  template IkWorkspace<N> make_workspace<N>(const IkModel<N>&);                                          \
  template IkStatus solve<N>(const IkModel<N>&, IkWorkspace<N>&, const Vec3&, const Vec<N>*, IkResult<N>&) \
      noexcept;

ARMLOOP_IK_INSTANTIATE(2)
ARMLOOP_IK_INSTANTIATE(7)
#undef ARMLOOP_IK_INSTANTIATE

}  // namespace armloop::ik
