// The templates are not tied to the two-link arm: a three-joint arm with
// a trivial model runs through the same trajectory and controller code
// (definitions from armloop/core/impl/, instantiated here).
#include <gtest/gtest.h>

#include "armloop/core/impl/control_step.hpp"
#include "armloop/core/impl/init_workspace.hpp"
#include "armloop/core/impl/trajectory_factory.hpp"
#include "temp_dir.hpp"

namespace armloop {
namespace {

// Three decoupled unit inertias without gravity: M = I, C = 0, G = 0.
struct UnitInertias {
  void compute(const Vec<3>&, const Vec<3>&, Mat<3>& M, Mat<3>& C, Vec<3>& G) const noexcept {
    M.setIdentity();
    C.setZero();
    G.setZero();
  }
};

TEST(ThreeJoints, CsvRoundTripUsesTheThreeJointHeader) {
  const testing::TempDir dir;
  SinesSpec spec;
  spec.amplitude_rad[2] = 0.5;
  const SinesTrajectory<3> sines(spec, Vec<3>(0.1, 0.2, 0.3));
  write_trajectory_csv(sines, 100.0, 3.0, dir.file("three.csv"));
  std::ifstream file(dir.file("three.csv"));
  std::string header;
  std::getline(file, header);
  EXPECT_EQ(header, "t,q1,q2,q3,dq1,dq2,dq3,ddq1,ddq2,ddq3");
  const auto loaded = make_trajectory<3>(dir.file("three.csv"), Vec<3>::Zero());
  Reference<3> a, b;
  sines.sample(2.5, a);
  loaded->sample(2.5, b);
  EXPECT_EQ(a.q, b.q);
  EXPECT_THROW(CsvTrajectory<2>::load(dir.file("three.csv")), std::runtime_error);
}

TEST(ThreeJoints, ControlStepTracksWithAnyModel) {
  const Vec<3> anchor(0.1, 0.2, 0.3);
  SinesSpec spec;
  spec.amplitude_rad[2] = 0.5;
  const SinesTrajectory<3> sines(spec, anchor);
  const Trajectory<3>* trajectories[] = {&sines};
  ControllerParams<3, UnitInertias> params;
  params.gains = {Vec<3>::Constant(50.0), Vec<3>::Constant(500.0), Vec<3>::Constant(20.0),
                  Vec<3>::Constant(100.0)};
  params.limits.tau_max = Vec<3>::Constant(100.0);
  ControllerWorkspace<3> ws;
  init_workspace(ws, trajectories, 1, anchor);
  JointFeedback<3> feedback;
  feedback.q = anchor;
  feedback.axis_state.fill(8);
  ControlOutput<3> out;
  OperatorRequest request;
  request.start = true;
  control_step(params, ws, feedback, request, out);
  EXPECT_EQ(out.mode, LoopMode::kTrack);
  // Perfect tracking of a unit inertia needs exactly the reference acceleration.
  for (int k = 1; k < 2000; ++k) {
    Reference<3> ref;
    sines.sample(k * params.dt, ref);
    feedback.q = ref.q;
    feedback.dq = ref.dq;
    control_step(params, ws, feedback, OperatorRequest{}, out);
    ASSERT_EQ(out.mode, LoopMode::kTrack);
    ASSERT_LT((out.tau - ref.ddq).cwiseAbs().maxCoeff(), 1e-9) << k;
  }
}

}  // namespace
}  // namespace armloop
