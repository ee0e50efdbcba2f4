// Everything control_step runs for the two-link arm, instantiated in one
// object compiled with -fno-exceptions -fno-rtti. check_tick_symbols.cmake
// then lists what that object needs from outside: libm and memcpy/memset
// only, so no allocator, exception, I/O or OS call can hide in the tick.
#include "armloop/core/impl/control_step.hpp"
#include "armloop/core/impl/csv_trajectory_sample.hpp"
#include "armloop/core/impl/sines_trajectory_sample.hpp"
#include "armloop/core/twolink_model.hpp"

namespace armloop {
template void control_step<2, TwoLinkModel>(const ControllerParams<2, TwoLinkModel>&,
                                            ControllerWorkspace<2>&, const JointFeedback<2>&,
                                            const OperatorRequest&, ControlOutput<2>&) noexcept;
template void SinesTrajectory<2>::sample(double, Reference<2>&) const noexcept;
template void CsvTrajectory<2>::sample(double, Reference<2>&) const noexcept;
}  // namespace armloop
