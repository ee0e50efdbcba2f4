#include "armloop/core/impl/csv_trajectory.hpp"

namespace armloop {
template class CsvTrajectory<2>;
}  // namespace armloop
