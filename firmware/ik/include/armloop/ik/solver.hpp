// Position-only inverse kinematics with joint limits: damped least squares
// (Levenberg-Marquardt) on the analytic position Jacobian, from a seed (given
// q, the seed network, or the home pose), then a bounded number of
// deterministic restarts. Time is bounded: at most
// (1 + max_restarts) * max_iterations FK + Jacobian evaluations per solve.
// docs/ik_firmware.md has the algorithm, the bounds and measured numbers.
//
//   // set-up (may throw std::invalid_argument)
//   const auto model = armloop::ik::make_tsai7_model(armloop::ik::SeedKind::kNetF32);
//   auto ws = armloop::ik::make_workspace(model);
//   // real time (noexcept, no allocation)
//   armloop::ik::IkResult<7> r;
//   armloop::ik::solve(model, ws, target_m, nullptr, r);
//   if (r.status == armloop::ik::IkStatus::kConverged) use(r.q);
//
// The status says what q is, every time:
//   kConverged     |p(q) - target| <= tolerance_m.
//   kNotConverged  the target is inside the reach sphere but no attempt got
//                  within tolerance (joint limits or the bounded search):
//                  q is the closest reach found, err_m its distance.
//   kUnreachable   the target is outside the reach sphere (farther from the
//                  base point than the sum of the link offsets): q is the
//                  closest reach of one attempt, err_m its distance.
//   kInvalidInput  the target or the given seed is not finite: only status,
//                  err_m (= +inf), iterations and restarts (0) are written;
//                  out.q and out.reached_m are left as they were.
// Outside kInvalidInput, q is finite and within the limits, reached_m = p(q).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>

#include "armloop/ik/arms.hpp"
#include "armloop/ik/kinematics.hpp"
#include "armloop/ik/seed.hpp"

namespace armloop::ik {

enum class IkStatus : uint8_t {
  kConverged = 0,
  kNotConverged = 1,
  kUnreachable = 2,
  kInvalidInput = 3,
};

// "converged", "not_converged", "unreachable", "invalid_input".
const char* to_string(IkStatus status) noexcept;

struct IkOptions {
  double tolerance_m = 1e-4;     // success: end point within 0.1 mm
  int max_iterations = 15;       // FK + Jacobian evaluations per attempt
  int max_restarts = 12;         // further attempts from random q in the limits
  // Damping lambda = mu * |e|^2 + lambda_min (|e| in m), the Chan / Sugihara
  // form: strong far away, vanishing near the solution (Gauss-Newton's
  // quadratic convergence). mu adapts: x mu_down on an accepted step,
  // x mu_up on a rejected one; an attempt ends when mu > mu_max (stalled).
  double mu_initial = 1.0;
  double mu_down = 0.5;
  double mu_up = 8.0;
  double mu_min = 1e-3;
  double mu_max = 1e4;
  double lambda_min = 1e-9;      // m^2, keeps J J^T + lambda I invertible
  double max_step_rad = 1.0;     // 2-norm cap of one joint step
  // An attempt also ends when the error shrank by less than this share over
  // the last stall_window accepted steps (a local minimum or a limit).
  double stall_ratio = 0.1;
  int stall_window = 3;
  uint64_t restart_seed = 0x1c0ffee5eedull;  // splitmix64; re-seeded every solve
};

template <int N>
struct IkModel {
  AxisChain<N> chain;
  JointLimits<N> limits;
  IkOptions options;
  Vec<N> home = Vec<N>::Zero();   // rad, the start without seed q or net
  double reach_m = 0.0;           // reach_radius(chain)
  const SeedNet* seed_net = nullptr;
};

// Set-up: checks everything is finite, axes are unit (normalised here when
// nonzero), lower < upper, options positive and bounded (iterations 1..10000,
// restarts 0..1000). home defaults to the middle of the limits. Throws
// std::invalid_argument naming the field. seed_net must have n_joints == N.
template <int N>
IkModel<N> make_model(const AxisChain<N>& chain, const JointLimits<N>& limits,
                      const IkOptions& options = {}, const SeedNet* seed_net = nullptr);

// Set-up: the named arms (arms.hpp). tsai7 looks its seed net up with
// find_seed_net("tsai7", kind); a kind this build lacks falls back to none
// (check model.seed_net).
IkModel<7> make_tsai7_model(SeedKind seed = SeedKind::kNone, const IkOptions& options = {});
IkModel<2> make_twolink_model(const IkOptions& options = {});

struct ScratchDeleter {
  void operator()(std::byte* p) const noexcept { ::operator delete[](p, std::align_val_t(64)); }
};

template <int N>
struct IkWorkspace {
  Jacobian<N> jacobian = Jacobian<N>::Zero();  // at the current q
  Jacobian<N> trial = Jacobian<N>::Zero();     // at a trial step's q
  Jacobian<N> masked = Jacobian<N>::Zero();    // columns of joints held at a limit zeroed
  std::unique_ptr<std::byte[], ScratchDeleter> seed_scratch;  // the seed net's scratch
};

// Set-up: allocates the seed net's scratch (64-byte aligned). Throws std::bad_alloc.
template <int N>
IkWorkspace<N> make_workspace(const IkModel<N>& model);

template <int N>
struct IkResult {
  Vec<N> q = Vec<N>::Zero();          // rad
  Vec3 reached_m = Vec3::Zero();      // m, p(q)
  double err_m = 0.0;                 // m, |p(q) - target|
  int iterations = 0;                 // FK + Jacobian evaluations, all attempts
  int restarts = 0;                   // attempts after the first
  bool net_seeded = false;            // the first attempt started from the net
  IkStatus status = IkStatus::kInvalidInput;
};

template <typename T>
struct NonDeduced {  // lets callers pass nullptr as the seed (std::type_identity in C++20)
  using type = T;
};

// Real-time: noexcept, no allocation, bounded time (see the top). seed_q
// (rad, may be nullptr) is the first attempt's start, clamped into the
// limits; without it the model's seed net, without that the home pose.
// Returns out.status.
template <int N>
IkStatus solve(const IkModel<N>& model, IkWorkspace<N>& ws, const Vec3& target_m,
               const typename NonDeduced<Vec<N>>::type* seed_q, IkResult<N>& out) noexcept;

}  // namespace armloop::ik
