// One frame as the C++ ODrive codec (armloop::can::decode) understands it:
//   [ok] node=1 Get_Encoder_Estimates pos_rev=1.5 vel_rev_s=-2.25
//   [ok] node=1 request Get_Torques
//   [ok] Sim_Sync step=42
//   [wrong_length] node=1
// Field names are the codec's struct members; floats print with %.9g so a
// float32 reads back exactly.
#pragma once

#include <string>

#include "armloop/io/can_bus.hpp"

namespace armloop::probe {

std::string describe_decoded(const io::CanFrame& frame);

}  // namespace armloop::probe
