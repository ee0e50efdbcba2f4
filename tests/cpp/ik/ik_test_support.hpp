// Random poses for the ik suites: a q drawn uniformly inside the limits, and
// the FK target of one (reachable by construction).
#pragma once

#include "armloop/core/splitmix64.hpp"
#include "armloop/ik/arms.hpp"
#include "armloop/ik/kinematics.hpp"

namespace armloop::ik::test {

template <int N>
Vec<N> random_q(SplitMix64& rng, const JointLimits<N>& l) {
  Vec<N> q;
  for (int j = 0; j < N; ++j) q[j] = rng.next_in(l.lower[j], l.upper[j]);
  return q;
}

// The position of a random q of `model` (an IkModel: .chain and .limits).
template <typename Model>
Vec3 random_reachable_target(SplitMix64& rng, const Model& model) {
  return fk_position(model.chain, random_q(rng, model.limits));
}

}  // namespace armloop::ik::test
