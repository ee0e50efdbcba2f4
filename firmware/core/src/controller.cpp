#include "armloop/core/impl/control_step.hpp"
#include "armloop/core/impl/init_workspace.hpp"
#include "armloop/core/twolink_model.hpp"

namespace armloop {
template void init_workspace<2>(ControllerWorkspace<2>&, const Trajectory<2>* const*, int,
                                const Vec<2>&, const LearnedNets<2>&, ControllerKind);
template void control_step<2, TwoLinkModel>(const ControllerParams<2, TwoLinkModel>&,
                                            ControllerWorkspace<2>&, const JointFeedback<2>&,
                                            const OperatorRequest&, ControlOutput<2>&) noexcept;
}  // namespace armloop
