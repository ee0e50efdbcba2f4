// The control core as a microcontroller image would hold it: the tick
// (control_step: ASMC, safety checks, fault latching, saturation) for the
// two-link arm, and, when ARMLOOP_MCU_MODEL names a committed model
// (firmware/models/<name>.h), that network over the C99 NN runtime with
// statically allocated state and scratch. Built for a Cortex-M7 by the
// `baremetal` preset to measure text/data/bss (arm-none-eabi-size); the bus
// I/O of a real board (an FDCAN driver) is the board's own layer and not
// part of it. Nothing here allocates: there is no heap in the image (the
// build checks the symbols).
#include <cstddef>
#include <cstdint>
#include <string>

#include "armloop/core/impl/control_step.hpp"
#include "armloop/core/twolink_defaults.hpp"
#include "armloop/core/twolink_model.hpp"

#ifdef ARMLOOP_MCU_MODEL
extern "C" {
#include ARMLOOP_MCU_MODEL_HEADER
}
#include "armloop_nn/armloop_nn.h"
#endif

namespace {

using namespace armloop;

// A fixed pose as the trajectory: trajectory generators (sines, CSV) are
// set-up code with heap-built tables; a board streams its reference or
// builds one into a static table.
class StaticPose final : public Trajectory<2> {
 public:
  void sample(double, Reference<2>& out) const noexcept override {
    out.q = Vec2(-1.5707963267948966, 0.0);
    out.dq.setZero();
    out.ddq.setZero();
  }
  double duration() const noexcept override { return 1e9; }
  const std::string& name() const noexcept override { return name_; }

 private:
  std::string name_;  // empty: no allocation
};

#ifdef ARMLOOP_MCU_MODEL
#define MCU_CAT_(a, b) a##b
#define MCU_CAT(a, b) MCU_CAT_(a, b)
#define MCU_MODEL MCU_CAT(ARMLOOP_MCU_MODEL, _model)
#define MCU_HIDDEN MCU_CAT(ARMLOOP_MCU_MODEL_UPPER, _HIDDEN_SIZE)
#define MCU_FC MCU_CAT(ARMLOOP_MCU_MODEL_UPPER, _FC_SIZE)

// Caller-owned, 64-byte aligned state and scratch (the runtime's contract),
// sized at compile time from the model's dimensions with bounds that cover
// every cell and precision of firmware/nn (state: an f32 LSTM's h and c;
// scratch: an int8 LSTM step's gate accumulators plus the head); init
// checks them against the runtime's exact _state_size/_buffer_size. For
// the 200-unit models they exceed the exact sizes by at most ~1.1 KB.
constexpr std::size_t kStateBytes = 8 * MCU_HIDDEN + 128;
constexpr std::size_t kScratchBytes = 44 * MCU_HIDDEN + 4 * MCU_FC + 1024;
alignas(ARMLOOP_NN_ALIGNMENT) unsigned char g_state[kStateBytes];
alignas(ARMLOOP_NN_ALIGNMENT) unsigned char g_scratch[kScratchBytes];

// The model behind the core's InverseDynamicsNet; features in the order the
// exporter trained on (q, dq, ddq).
class StaticNet final : public InverseDynamicsNet<2> {
 public:
  bool init() noexcept {
#if ARMLOOP_MCU_MODEL_S8
    ok_ = armloop_nn_rnn_s8_validate(&MCU_MODEL) == ARMLOOP_NN_OK &&
          armloop_nn_rnn_s8_state_size(&MCU_MODEL) <= kStateBytes &&
          armloop_nn_rnn_s8_buffer_size(&MCU_MODEL) <= kScratchBytes;
#else
    ok_ = armloop_nn_rnn_f32_validate(&MCU_MODEL) == ARMLOOP_NN_OK &&
          armloop_nn_rnn_f32_state_size(&MCU_MODEL) <= kStateBytes &&
          armloop_nn_rnn_f32_buffer_size(&MCU_MODEL) <= kScratchBytes;
#endif
    reset();
    return ok_;
  }
  void reset() noexcept override {
#if ARMLOOP_MCU_MODEL_S8
    armloop_nn_rnn_s8_reset(&MCU_MODEL, g_state);
#else
    armloop_nn_rnn_f32_reset(&MCU_MODEL, g_state);
#endif
  }
  bool step(const Vec2& q, const Vec2& dq, const Vec2& ddq, Vec2& tau) noexcept override {
    if (!ok_) return false;
    const double x[6] = {q(0), q(1), dq(0), dq(1), ddq(0), ddq(1)};
    double y[2];
#if ARMLOOP_MCU_MODEL_S8
    int32_t acc[2];
    const armloop_nn_status s = armloop_nn_rnn_s8_step(&MCU_MODEL, g_state, g_scratch, x, y, acc);
#else
    const armloop_nn_status s = armloop_nn_rnn_f32_step(&MCU_MODEL, g_state, g_scratch, x, y);
#endif
    tau = Vec2(y[0], y[1]);
    return s == ARMLOOP_NN_OK;
  }

 private:
  bool ok_ = false;
};
StaticNet g_net;
#endif

StaticPose g_pose;
ControllerParams<2, TwoLinkModel> g_params{TwoLinkModel(TwoLinkParams::slotine_li()),
                                           paper_asmc_gains(twolink_default_tau_max()), {}, 1e-3};
ControllerWorkspace<2> g_workspace;
JointFeedback<2> g_feedback;
OperatorRequest g_request;
ControlOutput<2> g_output;

}  // namespace

// What a board's bus layer would fill in from its drives and read back
// (volatile: the compiler must keep the whole tick).
extern "C" {
volatile double armloop_mcu_feedback[4];  // q1, q2 (rad), dq1, dq2 (rad/s)
volatile double armloop_mcu_torque[2];    // N m
volatile uint32_t armloop_mcu_faults;
}

// Set-up without exceptions: what init_workspace does, for one trajectory.
extern "C" int armloop_mcu_setup(void) {
  g_params.limits.tau_max = twolink_default_tau_max();
  g_params.nn_torque_bound = 2.0 * g_params.limits.tau_max;
  g_params.limits.heartbeat_timeout_ticks = 250;
  g_workspace.trajectories[0] = &g_pose;
  g_workspace.num_trajectories = 1;
  g_workspace.mode = LoopMode::kHold;
  g_workspace.hold_q = Vec2(-1.5707963267948966, 0.0);
#ifdef ARMLOOP_MCU_MODEL
  if (!g_net.init()) return 1;
#if defined(ARMLOOP_MCU_CELL_GRU)
  g_workspace.nets.gru = &g_net;
  g_workspace.controller = ControllerKind::kGruAsmc;
#else
  g_workspace.nets.lstm = &g_net;
  g_workspace.controller = ControllerKind::kLstmAsmc;
#endif
#else
  g_workspace.controller = ControllerKind::kAsmc;
#endif
  return 0;
}

// One tick: called from the board's timer interrupt.
extern "C" void armloop_mcu_tick(void) {
  g_feedback.q = Vec2(armloop_mcu_feedback[0], armloop_mcu_feedback[1]);
  g_feedback.dq = Vec2(armloop_mcu_feedback[2], armloop_mcu_feedback[3]);
  control_step(g_params, g_workspace, g_feedback, g_request, g_output);
  armloop_mcu_torque[0] = g_output.tau(0);
  armloop_mcu_torque[1] = g_output.tau(1);
  armloop_mcu_faults = g_output.faults;
}
