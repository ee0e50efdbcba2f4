// The simulator engine in-process against a trivial host over a real UDP CAN
// bus: arming, lockstep Sim_Sync round trips, encoder frames against the
// truth, heartbeat rate, e-stop and Get_Error, the fault injections, the
// realtime clock, the drive watchdog, LCM truth and the end conditions.
// Needs multicast on loopback: skips with the reason when the bus can't work.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <lcm/lcm-cpp.hpp>
#include <string>
#include <vector>

#include "armloop/core/twolink_model.hpp"
#include "armloop_msgs/sim_truth_t.hpp"
#include "sim_test_host.hpp"

namespace armloop::sim {
namespace {

using namespace armloop::sim::testing;
using can::AxisState;
using can::MessageKind;

std::string temp_path(const std::string& name) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return (std::filesystem::temp_directory_path() /
          ("armloop_sim_" + std::string(info->name()) + "_" + std::to_string(::getpid()) + "_" + name))
      .string();
}

// Lockstep defaults for these tests: no LCM unless asked, a short idle exit.
SimOptions lockstep_options() {
  SimOptions o;
  o.bus = private_bus_config();
  o.truth_decimation = 0;
  o.idle_exit_s = 3.0;
  o.q0 = Vec2(-1.2, 0.5);  // not an equilibrium: without gravity compensation it falls
  return o;
}

// The host's controller: gravity compensation from the measured pose.
Vec2 gravity_at(const Vec2& q) {
  Vec2 g;
  TwoLinkModel().gravity(q, g);
  return g;
}

// Answers `steps` Sim_Syncs with gravity compensation. `before_torques(k)`
// may send more first: the engine integrates step k as soon as both torques
// are in, so only what comes before them acts on step k. Returns false if a
// sync went missing.
template <typename BeforeTorques>
bool serve_steps(TestHost& host, int64_t steps, BeforeTorques before_torques) {
  for (int64_t k = 0; k < steps; ++k) {
    const int64_t sync = host.wait_sync();
    if (sync != k) {
      ADD_FAILURE() << "expected Sim_Sync " << k << ", got " << sync;
      return false;
    }
    before_torques(k);
    host.send_torques(gravity_at(host.measured_q()));
  }
  return true;
}

// (A free function: GCC 12's UBSan breaks lcm-cpp's member-function subscribe.)
void collect_truth(const lcm::ReceiveBuffer*, const std::string&, const armloop_msgs::sim_truth_t* msg,
                   std::vector<armloop_msgs::sim_truth_t>* out) {
  out->push_back(*msg);
}

void end_run(TestHost& host) {
  for (int j = 0; j < kJoints; ++j) host.send(can::encode(host.node(j), can::SetAxisState{AxisState::kIdle}));
}

TEST(SimEngine, LockstepEncoderFramesCarryTheTruthAndHeartbeatsKeepTheirRate) {
  ARMLOOP_OPEN_BUS_OR_SKIP(buses);
  SimOptions o = lockstep_options();
  o.drives[0].mapping = can::DriveMapping{2.0, -1, 0.1};  // a real mapping, to catch unit mistakes
  o.drives[1].mapping = can::DriveMapping{1.0, 1, -0.3};
  o.heartbeat_rate_hz = 50.0;  // every 20 steps
  o.truth_csv_path = temp_path("truth.csv");
  EngineThread engine(o, *buses.sim);
  TestHost host(*buses.host, o);
  host.arm();
  constexpr int64_t kSteps = 300;
  ASSERT_TRUE(serve_steps(host, kSteps, [](int64_t) {}));
  end_run(host);
  const SimStats stats = engine.join();

  EXPECT_EQ(stats.end_reason, EndReason::kHostIdle);
  EXPECT_EQ(stats.steps, kSteps);
  EXPECT_NEAR(stats.sim_time_s, kSteps * 1e-3, 1e-9);
  EXPECT_EQ(stats.frames.tx_failed, 0u);

  const auto rows = read_csv(o.truth_csv_path);
  ASSERT_EQ(rows.size(), static_cast<size_t>(kSteps));
  for (int j = 0; j < kJoints; ++j) {
    const auto encoders = host.from(j, MessageKind::kEncoderEstimates);
    std::vector<const Received*> by_step(kSteps, nullptr);
    for (const Received& r : encoders) {
      if (r.step < kSteps) by_step[r.step] = &r;
    }
    const can::DriveMapping& map = o.drives[j].mapping;
    for (int64_t k = 0; k < kSteps; ++k) {
      ASSERT_NE(by_step[k], nullptr) << "joint " << j << ": no encoder frame before Sim_Sync " << k;
      const double q = rows[k][kQ1 + j], dq = rows[k][kDq1 + j];
      EXPECT_EQ(by_step[k]->msg.encoder.pos_rev, static_cast<float>(map.motor_position_rev(q))) << k;
      EXPECT_EQ(by_step[k]->msg.encoder.vel_rev_s, static_cast<float>(map.motor_velocity_rev_s(dq))) << k;
    }
    // Cyclic heartbeats exactly on steps 0, 20, 40, ... (no state changed in the run).
    int64_t cyclic = 0;
    for (const Received& r : host.from(j, MessageKind::kHeartbeat)) {
      if (r.step < 1 || r.step >= kSteps) continue;  // step 0 also has the arming heartbeat
      EXPECT_EQ(r.step % 20, 0) << "heartbeat before Sim_Sync " << r.step;
      EXPECT_EQ(r.msg.heartbeat.axis_state, AxisState::kClosedLoopControl);
      ++cyclic;
    }
    EXPECT_EQ(cyclic, kSteps / 20 - 1);
  }
  // The ZOH torque was the host's command and it held the arm up.
  for (int64_t k = 1; k < kSteps; ++k) {
    const Vec2 q(rows[k][kQ1], rows[k][kQ2]);
    EXPECT_LT((q - o.q0).cwiseAbs().maxCoeff(), 1e-3) << "arm moved at step " << k;
    EXPECT_NEAR(rows[k][kTau1], gravity_at(q)(0), 1e-3);
    EXPECT_NEAR(rows[k][kTau2], gravity_at(q)(1), 1e-3);
    EXPECT_EQ(rows[k][kState1], 8.0);
    EXPECT_EQ(rows[k][kErr2], 0.0);
  }
  std::filesystem::remove(o.truth_csv_path);
}

TEST(SimEngine, PublishesDecimatedTruthOverLcm) {
  ARMLOOP_OPEN_BUS_OR_SKIP(buses);
  SimOptions o = lockstep_options();
  o.truth_csv_path = temp_path("truth.csv");
  o.truth_decimation = 10;
  o.lcm_url = "udpm://239.255.76.67:" + std::to_string(7700 + ::getpid() % 200) + "?ttl=0";
  lcm::LCM listener(o.lcm_url);
  if (!listener.good()) GTEST_SKIP() << "LCM cannot be created here (no multicast route?): " << o.lcm_url;
  std::vector<armloop_msgs::sim_truth_t> truth_msgs;
  listener.subscribeFunction("ARMLOOP_SIM_TRUTH", &collect_truth, &truth_msgs);

  EngineThread engine(o, *buses.sim);
  TestHost host(*buses.host, o);
  host.arm();
  constexpr int64_t kSteps = 100;
  ASSERT_TRUE(serve_steps(host, kSteps, [](int64_t) {}));
  end_run(host);
  const SimStats stats = engine.join();
  EXPECT_EQ(stats.truth_published, static_cast<uint64_t>(kSteps / 10));
  while (listener.handleTimeout(50) > 0) {
  }
  const auto rows = read_csv(o.truth_csv_path);
  ASSERT_EQ(rows.size(), static_cast<size_t>(kSteps));
  ASSERT_EQ(truth_msgs.size(), static_cast<size_t>(kSteps / 10));
  for (size_t i = 0; i < truth_msgs.size(); ++i) {
    const auto& m = truth_msgs[i];
    EXPECT_EQ(m.step, static_cast<int64_t>(10 * (i + 1)));
    ASSERT_EQ(m.num_joints, 2);
    EXPECT_NEAR(m.sim_time_s, static_cast<double>(m.step) * 1e-3, 1e-9);
    if (m.step < kSteps) {  // the state after step `step - 1` is CSV row `step`
      EXPECT_EQ(m.q[0], rows[m.step][kQ1]);
      EXPECT_EQ(m.dq[1], rows[m.step][kDq2]);
    }
    EXPECT_EQ(m.tau_applied[0], rows[m.step - 1][kTau1]);  // ... and the torque of step `step - 1`
    EXPECT_EQ(m.axis_state[0], 8);
    EXPECT_EQ(m.axis_error[1], 0);
  }
  std::filesystem::remove(o.truth_csv_path);
}

TEST(SimEngine, EstopAndGetErrorOverTheBus) {
  ARMLOOP_OPEN_BUS_OR_SKIP(buses);
  SimOptions o = lockstep_options();
  o.truth_csv_path = temp_path("truth.csv");
  EngineThread engine(o, *buses.sim);
  TestHost host(*buses.host, o);
  host.arm();
  // Joint 1 e-stopped at step 50, joint 0 at 65: disarmed drives do not end
  // the run, the host does (all 80 steps are served).
  ASSERT_TRUE(serve_steps(host, 80, [&](int64_t k) {
    if (k == 50) host.send(can::encode_estop(host.node(1)));
    if (k == 60) host.send(can::encode_request(host.node(1), can::Cmd::kGetError));
    if (k == 65) host.send(can::encode_estop(host.node(0)));
  }));
  end_run(host);
  const SimStats stats = engine.join();
  EXPECT_EQ(stats.end_reason, EndReason::kHostIdle);
  EXPECT_EQ(stats.steps, 80);
  EXPECT_EQ(stats.axes[0].active_errors, can::axis_error::kEstopRequested);
  EXPECT_EQ(stats.axes[1].active_errors, can::axis_error::kEstopRequested);

  // An immediate heartbeat reports the e-stop, then Get_Error the detail.
  bool heartbeat_seen = false;
  for (const Received& r : host.from(1, MessageKind::kHeartbeat)) {
    if (r.step == 51 && r.msg.heartbeat.axis_error == can::axis_error::kEstopRequested) {
      EXPECT_EQ(r.msg.heartbeat.axis_state, AxisState::kIdle);
      heartbeat_seen = true;
    }
  }
  EXPECT_TRUE(heartbeat_seen);
  const auto errors = host.from(1, MessageKind::kErrorStatus);
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors[0].step, 61);
  EXPECT_EQ(errors[0].msg.error_status.active_errors, can::axis_error::kEstopRequested);
  EXPECT_EQ(errors[0].msg.error_status.disarm_reason, can::axis_error::kEstopRequested);

  const auto rows = read_csv(o.truth_csv_path);
  ASSERT_EQ(rows.size(), 80u);
  for (int k = 0; k < 80; ++k) {
    if (k < 50) {
      EXPECT_NE(rows[k][kTau2], 0.0) << k;
      EXPECT_EQ(rows[k][kState2], 8.0) << k;
    } else {
      EXPECT_EQ(rows[k][kTau2], 0.0) << "e-stopped drive applied torque at step " << k;
      EXPECT_EQ(rows[k][kState2], 1.0) << k;
      EXPECT_EQ(rows[k][kErr2], static_cast<double>(can::axis_error::kEstopRequested)) << k;
      if (k < 65) {
        EXPECT_NE(rows[k][kTau1], 0.0) << "the other drive must keep working";
      }
    }
    if (k >= 65) {
      EXPECT_EQ(rows[k][kTau1], 0.0) << k;
    }
  }
  std::filesystem::remove(o.truth_csv_path);
}

TEST(SimEngine, SilenceNanMalformedAndAxisErrorInjections) {
  ARMLOOP_OPEN_BUS_OR_SKIP(buses);
  SimOptions o = lockstep_options();
  o.truth_csv_path = temp_path("truth.csv");
  o.injections = {parse_injection("malformed@0.02", kJoints), parse_injection("nan@0.05:0:3", kJoints),
                  parse_injection("axis-error@0.08:0", kJoints), parse_injection("silence@0.1:1", kJoints)};
  EngineThread engine(o, *buses.sim);
  TestHost host(*buses.host, o);
  host.arm();
  ASSERT_TRUE(serve_steps(host, 150, [](int64_t) {}));
  end_run(host);
  const SimStats stats = engine.join();
  EXPECT_EQ(stats.end_reason, EndReason::kHostIdle);
  EXPECT_EQ(stats.frames.tx_malformed, static_cast<uint64_t>(kMalformedBurstSize));

  // malformed@0.02: the whole burst, before Sim_Sync 20, each rejected as designed.
  std::vector<can::DecodeStatus> rejected;
  for (const Received& r : host.log) {
    if (r.status != can::DecodeStatus::kOk) {
      EXPECT_EQ(r.step, 20);
      rejected.push_back(r.status);
    }
  }
  const std::vector<can::DecodeStatus> expected{can::DecodeStatus::kWrongLength, can::DecodeStatus::kWrongLength,
                                                can::DecodeStatus::kExtendedId, can::DecodeStatus::kUnknownCommand,
                                                can::DecodeStatus::kErrorFrame};
  EXPECT_EQ(rejected, expected);

  // nan@0.05:0:3: exactly steps 50, 51, 52 of joint 0.
  for (const Received& r : host.from(0, MessageKind::kEncoderEstimates)) {
    const bool corrupted = r.step >= 50 && r.step <= 52;
    EXPECT_EQ(std::isnan(r.msg.encoder.pos_rev), corrupted) << "step " << r.step;
    EXPECT_TRUE(std::isfinite(r.msg.encoder.vel_rev_s));
  }

  // axis-error@0.08:0: DRV_FAULT and IDLE from step 80 on, reported at once.
  const auto rows = read_csv(o.truth_csv_path);
  ASSERT_EQ(rows.size(), 150u);
  for (int k = 0; k < 150; ++k) {
    EXPECT_EQ(rows[k][kErr1], k < 80 ? 0.0 : static_cast<double>(can::axis_error::kDrvFault)) << k;
    EXPECT_EQ(rows[k][kState1], k < 80 ? 8.0 : 1.0) << k;
  }
  bool fault_heartbeat = false;
  for (const Received& r : host.from(0, MessageKind::kHeartbeat)) {
    fault_heartbeat |= r.step == 80 && r.msg.heartbeat.axis_error == can::axis_error::kDrvFault;
  }
  EXPECT_TRUE(fault_heartbeat);

  // silence@0.1:1: joint 1 says nothing from step 100 on, but still obeys.
  int64_t last_step_heard = -1;
  for (const Received& r : host.log) {
    if (r.status == can::DecodeStatus::kOk && r.msg.kind != MessageKind::kSimSync && r.msg.node_id == host.node(1)) {
      last_step_heard = std::max(last_step_heard, r.step);
    }
  }
  EXPECT_EQ(last_step_heard, 99);
  EXPECT_NE(rows[149][kTau2], 0.0);
  EXPECT_EQ(rows[149][kState2], 8.0);
  std::filesystem::remove(o.truth_csv_path);
}

TEST(SimEngine, DisturbanceAndDurationEndTheRunOnTime) {
  ARMLOOP_OPEN_BUS_OR_SKIP(buses);
  SimOptions o = lockstep_options();
  o.truth_csv_path = temp_path("truth.csv");
  o.duration_s = 0.1;
  o.arm.disturbance.enabled = true;
  o.arm.disturbance.start_time_s = 0.07;
  EngineThread engine(o, *buses.sim);
  TestHost host(*buses.host, o);
  host.arm();
  ASSERT_TRUE(serve_steps(host, 100, [](int64_t) {}));
  const SimStats stats = engine.join();
  EXPECT_EQ(stats.end_reason, EndReason::kDuration);
  EXPECT_EQ(stats.steps, 100);
  const auto rows = read_csv(o.truth_csv_path);
  ASSERT_EQ(rows.size(), 100u);
  for (int k = 0; k < 100; ++k) {
    EXPECT_EQ(rows[k][kDist1], k < 70 ? 0.0 : 250.0) << k;
    EXPECT_EQ(rows[k][kDist2], k < 70 ? 0.0 : 100.0) << k;
  }
  std::filesystem::remove(o.truth_csv_path);
}

TEST(SimEngine, RealtimeStepsAtWallRateWithoutSimSync) {
  ARMLOOP_OPEN_BUS_OR_SKIP(buses);
  SimOptions o = lockstep_options();
  o.clock = ClockMode::kRealtime;
  o.duration_s = 0.3;
  o.encoder_rate_hz = 500.0;
  EngineThread engine(o, *buses.sim);
  TestHost host(*buses.host, o);
  host.arm();
  const auto start = Clock::now();
  while (!engine.done() && Clock::now() - start < std::chrono::seconds(3)) {
    host.listen(std::chrono::milliseconds(2));
    host.send_torques(gravity_at(host.measured_q()));
  }
  const SimStats stats = engine.join();
  EXPECT_EQ(stats.end_reason, EndReason::kDuration);
  EXPECT_EQ(stats.steps, 300);
  EXPECT_GT(stats.run_wall_time_s, 0.29);
  EXPECT_LT(stats.run_wall_time_s, 2.0);  // loose: a loaded machine may stretch it
  EXPECT_TRUE(host.sync_steps.empty());
  const auto encoders = host.from(0, MessageKind::kEncoderEstimates).size();
  EXPECT_GE(encoders, 150u);  // 500 Hz for 0.3 s, plus the set-up ones at 100 Hz
  EXPECT_EQ(stats.axes[0].active_errors, 0u);
}

TEST(SimEngine, RealtimeWatchdogDisarmsASilentHost) {
  ARMLOOP_OPEN_BUS_OR_SKIP(buses);
  SimOptions o = lockstep_options();
  o.clock = ClockMode::kRealtime;
  o.duration_s = 0.3;
  o.truth_csv_path = temp_path("truth.csv");
  EngineThread engine(o, *buses.sim);
  TestHost host(*buses.host, o);
  host.arm();
  // armed, but no torque ever comes; listen well past the run (0.3 s): on a
  // loaded host the last heartbeats arrive late
  host.listen(std::chrono::milliseconds(1000));
  const SimStats stats = engine.join();
  EXPECT_EQ(stats.end_reason, EndReason::kDuration);  // tripped drives do not end the run
  // Both trip once more than 0.1 simulated s passed since arming (t = 0). A
  // row's errors are those after its step, so row k is checked at t = (k+1) ms.
  const auto rows = read_csv(o.truth_csv_path);
  ASSERT_EQ(rows.size(), 300u);
  for (int k = 0; k < 300; ++k) {
    const double expected = k < 99 ? 0.0 : static_cast<double>(can::axis_error::kWatchdogTimerExpired);
    if (k == 99) continue;  // ends at t = 0.1 exactly: either side, by rounding
    EXPECT_EQ(rows[k][kErr1], expected) << k;
    EXPECT_EQ(rows[k][kErr2], expected) << k;
  }
  std::filesystem::remove(o.truth_csv_path);
  for (int j = 0; j < kJoints; ++j) {
    EXPECT_EQ(stats.axes[j].active_errors, can::axis_error::kWatchdogTimerExpired);
    EXPECT_EQ(stats.axes[j].counters.watchdog_trips, 1u);
    bool reported = false;
    for (const Received& r : host.from(j, MessageKind::kHeartbeat)) {
      reported |= r.msg.heartbeat.axis_error == can::axis_error::kWatchdogTimerExpired;
    }
    EXPECT_TRUE(reported) << "joint " << j;
  }
}

TEST(SimEngine, ServesTheStartPoseUntilArmedThenIdleExits) {
  ARMLOOP_OPEN_BUS_OR_SKIP(buses);
  SimOptions o = lockstep_options();
  o.idle_exit_s = 0.5;
  EngineThread engine(o, *buses.sim);
  TestHost host(*buses.host, o);
  host.listen(std::chrono::milliseconds(300));  // listens only: never a host frame
  const SimStats stats = engine.join();
  EXPECT_EQ(stats.end_reason, EndReason::kIdleExit);
  EXPECT_EQ(stats.steps, 0);
  EXPECT_GT(stats.wall_time_s, 0.5);
  // 100 Hz encoder estimates of the start pose and 10 Hz heartbeats, IDLE.
  const auto encoders = host.from(0, MessageKind::kEncoderEstimates);
  EXPECT_GE(encoders.size(), 15u);
  EXPECT_LE(encoders.size(), 45u);
  EXPECT_NEAR(o.drives[0].mapping.joint_position_rad(encoders.back().msg.encoder.pos_rev), o.q0(0), 1e-6);
  const auto heartbeats = host.from(1, MessageKind::kHeartbeat);
  EXPECT_GE(heartbeats.size(), 2u);
  EXPECT_LE(heartbeats.size(), 5u);
  for (const Received& r : heartbeats) EXPECT_EQ(r.msg.heartbeat.axis_state, AxisState::kIdle);
  EXPECT_TRUE(host.sync_steps.empty());
}

TEST(SimEngine, StopRequestEndsTheRun) {
  ARMLOOP_OPEN_BUS_OR_SKIP(buses);
  EngineThread engine(lockstep_options(), *buses.sim);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  engine.request_stop();
  EXPECT_EQ(engine.join().end_reason, EndReason::kStopRequested);
}

}  // namespace
}  // namespace armloop::sim
