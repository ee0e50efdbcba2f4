#include "armloop/core/impl/trajectory_factory.hpp"

namespace armloop {
template std::unique_ptr<Trajectory<2>> make_trajectory<2>(const std::string&, const Vec<2>&);
template void write_trajectory_csv<2>(const Trajectory<2>&, double, double, const std::string&);
}  // namespace armloop
