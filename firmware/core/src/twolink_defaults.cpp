#include "armloop/core/twolink_defaults.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace armloop {

ControllerParams<2, TwoLinkModel> twolink_default_params(double rate_hz) {
  if (!(std::isfinite(rate_hz) && rate_hz > 0.0)) {
    throw std::invalid_argument("twolink_default_params: loop rate must be finite and > 0 Hz, got " +
                                std::to_string(rate_hz));
  }
  constexpr double kHeartbeatTimeoutS = 0.25;  // 2.5 ODrive heartbeat periods (100 ms)
  ControllerParams<2, TwoLinkModel> params{TwoLinkModel(TwoLinkParams::slotine_li()),
                                           paper_asmc_gains(twolink_default_tau_max()),
                                           {},
                                           1.0 / rate_hz};
  params.limits.tau_max = twolink_default_tau_max();
  params.nn_torque_bound = 2.0 * params.limits.tau_max;  // why 2x: ControllerParams
  params.limits.heartbeat_timeout_ticks =
      static_cast<uint32_t>(std::ceil(kHeartbeatTimeoutS * rate_hz));
  return params;
}

}  // namespace armloop
