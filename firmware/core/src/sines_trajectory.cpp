#include "armloop/core/impl/sines_trajectory.hpp"

namespace armloop {
template class SinesTrajectory<2>;
}  // namespace armloop
