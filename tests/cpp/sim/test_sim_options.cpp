// armloop_sim's command line: the defaults the orchestrator relies on, every
// flag read into the right place, and bad values named in the error.
#include <gtest/gtest.h>

#include <cmath>
#include <initializer_list>
#include <stdexcept>
#include <string>
#include <vector>

#include "armloop/sim/sim_options.hpp"

namespace armloop::sim {
namespace {

SimOptions parse(std::initializer_list<const char*> args) {
  std::vector<std::string> storage{"armloop_sim"};
  storage.insert(storage.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& s : storage) argv.push_back(s.data());
  return SimOptions::parse(static_cast<int>(argv.size()), argv.data());
}

// The flag parse() must name when it rejects `args`.
void expect_rejected(std::initializer_list<const char*> args, const std::string& names) {
  try {
    parse(args);
    ADD_FAILURE() << "accepted " << *args.begin();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(names), std::string::npos) << e.what();
  }
}

TEST(SimOptions, DefaultsAreTheDocumentedOnes) {
  const SimOptions o = parse({});
  EXPECT_EQ(o.bus.kind, io::BusKind::kUdp);
  EXPECT_EQ(o.clock, ClockMode::kLockstep);
  EXPECT_EQ(o.rate_hz, 1000.0);
  EXPECT_EQ(o.arm.physics_dt, 0.00025);
  EXPECT_TRUE(std::isinf(o.duration_s));
  EXPECT_EQ(o.max_steps(), std::numeric_limits<int64_t>::max());
  EXPECT_EQ(o.drives[0].node_id, 0);
  EXPECT_EQ(o.drives[1].node_id, 1);
  EXPECT_EQ(o.drives[0].mapping.gear_ratio, 1.0);
  EXPECT_TRUE(std::isinf(o.drives[0].torque_limit_nm));
  EXPECT_EQ(o.drives[1].watchdog_timeout_s, 0.1);
  EXPECT_EQ(o.q0, Vec2(-1.5707963, 0.0));
  EXPECT_EQ(o.dq0, Vec2::Zero());
  EXPECT_EQ(o.arm.friction.viscous, Vec2(2.0, 1.0));
  EXPECT_EQ(o.arm.friction.coulomb, Vec2(1.5, 0.8));
  EXPECT_FALSE(o.arm.disturbance.enabled);
  EXPECT_EQ(o.arm.disturbance.torque, Vec2(250.0, 100.0));
  EXPECT_EQ(o.steps_per_heartbeat(), 100);
  EXPECT_EQ(o.steps_per_encoder(), 1);
  EXPECT_EQ(o.lcm_url, "udpm://239.255.76.67:7667?ttl=0");
  EXPECT_EQ(o.truth_decimation, 10);
  EXPECT_EQ(o.idle_exit_s, 5.0);
  EXPECT_TRUE(o.injections.empty());
}

TEST(SimOptions, ReadsEveryFlag) {
  const SimOptions o = parse({"--bus", "udp://239.74.163.9:43200", "--clock=realtime", "--rate", "500",
                              "--physics-dt", "0.0001", "--duration", "2.5", "--nodes", "4,9", "--gear",
                              "9,6", "--direction", "-1,1", "--zero-offset", "0.5,-0.25", "--q0", "0.1,-0.2",
                              "--dq0", "1,2", "--friction-viscous", "0,0.5", "--friction-coulomb", "0.1,0",
                              "--disturbance-time", "7", "--disturbance", "10,-20", "--heartbeat-rate", "50",
                              "--encoder-rate", "250", "--watchdog-timeout", "0", "--drive-torque-limit", "3",
                              "--lcm-url", "udpm://239.255.76.67:7668?ttl=0", "--truth-decimation", "0",
                              "--truth-csv", "/tmp/t.csv", "--stats-json", "/tmp/s.json", "--inject",
                              "nan@2:1:3", "--inject", "silence@1:0", "--idle-exit", "0"});
  EXPECT_EQ(o.bus.group, "239.74.163.9");
  EXPECT_EQ(o.bus.port, 43200);
  EXPECT_EQ(o.clock, ClockMode::kRealtime);
  EXPECT_EQ(o.rate_hz, 500.0);
  EXPECT_EQ(o.arm.physics_dt, 0.0001);
  EXPECT_EQ(o.max_steps(), 1250);
  EXPECT_EQ(o.drives[0].node_id, 4);  // fine in realtime: no Sim_Sync
  EXPECT_EQ(o.drives[1].node_id, 9);
  EXPECT_EQ(o.drives[0].mapping.gear_ratio, 9.0);
  EXPECT_EQ(o.drives[0].mapping.direction, -1);
  EXPECT_EQ(o.drives[1].mapping.zero_offset_rev, -0.25);
  EXPECT_EQ(o.q0, Vec2(0.1, -0.2));
  EXPECT_EQ(o.dq0, Vec2(1.0, 2.0));
  EXPECT_EQ(o.arm.friction.viscous, Vec2(0.0, 0.5));
  EXPECT_EQ(o.arm.friction.coulomb, Vec2(0.1, 0.0));
  EXPECT_TRUE(o.arm.disturbance.enabled);
  EXPECT_EQ(o.arm.disturbance.start_time_s, 7.0);
  EXPECT_EQ(o.arm.disturbance.torque, Vec2(10.0, -20.0));
  EXPECT_EQ(o.steps_per_heartbeat(), 10);
  EXPECT_EQ(o.steps_per_encoder(), 2);
  EXPECT_EQ(o.drives[1].watchdog_timeout_s, 0.0);
  EXPECT_EQ(o.drives[1].torque_limit_nm, 3.0);
  EXPECT_EQ(o.lcm_url, "udpm://239.255.76.67:7668?ttl=0");
  EXPECT_EQ(o.truth_decimation, 0);
  EXPECT_EQ(o.truth_csv_path, "/tmp/t.csv");
  EXPECT_EQ(o.stats_json_path, "/tmp/s.json");
  ASSERT_EQ(o.injections.size(), 2u);
  EXPECT_EQ(o.injections[0].kind, InjectionKind::kSilence);  // sorted by time
  EXPECT_EQ(o.injections[1].count, 3u);
  EXPECT_EQ(o.idle_exit_s, 0.0);
}

TEST(SimOptions, BadValuesNameTheirFlag) {
  expect_rejected({"--clock", "sometimes"}, "--clock");
  expect_rejected({"--rate", "fast"}, "--rate");
  expect_rejected({"--rate", "5"}, "--rate");
  expect_rejected({"--physics-dt", "0.001"}, "--physics-dt");
  expect_rejected({"--duration", "-1"}, "--duration");
  expect_rejected({"--nodes", "0"}, "--nodes");
  expect_rejected({"--nodes", "0,64"}, "--nodes");
  expect_rejected({"--nodes", "2,2"}, "--nodes");
  expect_rejected({"--nodes", "4,1"}, "--nodes");  // Sim_Sync's id in lockstep
  expect_rejected({"--direction", "2,1"}, "--direction");
  expect_rejected({"--gear", "0,1"}, "--gear");
  expect_rejected({"--q0", "0,inf"}, "--q0");
  expect_rejected({"--friction-coulomb", "-1,0"}, "--friction-coulomb");
  expect_rejected({"--friction-viscous", "nan,0"}, "--friction-viscous");
  expect_rejected({"--disturbance-time", "-3"}, "--disturbance-time");
  expect_rejected({"--heartbeat-rate", "7"}, "--heartbeat-rate");
  expect_rejected({"--heartbeat-rate", "0"}, "--heartbeat-rate");
  expect_rejected({"--encoder-rate", "2000"}, "--encoder-rate");
  expect_rejected({"--watchdog-timeout", "-0.1"}, "--watchdog-timeout");
  expect_rejected({"--drive-torque-limit", "0"}, "--drive-torque-limit");
  expect_rejected({"--truth-decimation", "-1"}, "--truth-decimation");
  expect_rejected({"--idle-exit", "-1"}, "--idle-exit");
  expect_rejected({"--inject", "boom@1"}, "--inject 'boom@1'");
  expect_rejected({"--bus", "tcp://x"}, "tcp://x");
  expect_rejected({"--no-such-flag", "1"}, "--no-such-flag");
}

TEST(SimOptions, UsageListsEveryFlag) {
  const std::string usage = SimOptions::usage();
  for (const char* flag :
       {"--bus", "--clock", "--rate", "--physics-dt", "--duration", "--nodes", "--gear", "--direction",
        "--zero-offset", "--q0", "--dq0", "--friction-viscous", "--friction-coulomb", "--disturbance-time",
        "--disturbance ", "--heartbeat-rate", "--encoder-rate", "--watchdog-timeout", "--drive-torque-limit",
        "--lcm-url", "--truth-decimation", "--truth-csv", "--stats-json", "--inject", "--idle-exit"}) {
    EXPECT_NE(usage.find(flag), std::string::npos) << flag;
  }
}

}  // namespace
}  // namespace armloop::sim
