// FirmwareOptions::parse: the defaults, every flag reaching its field, and
// every validation error naming the flag it is about.
#include <gtest/gtest.h>

#include <ostream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "argv.hpp"
#include "armloop/app/firmware_options.hpp"

namespace armloop::app {
namespace {

using testing::Argv;

FirmwareOptions parse(std::vector<std::string> args) {
  Argv a(args);
  return FirmwareOptions::parse(a.argc(), a.argv());
}

TEST(FirmwareOptions, Defaults) {
  const FirmwareOptions o = parse({});
  EXPECT_EQ(o.bus.kind, io::BusKind::kUdp);
  EXPECT_EQ(o.bus.group, "239.74.163.2");
  EXPECT_EQ(o.bus.port, 43113);
  EXPECT_EQ(o.loop.clock, ClockMode::kLockstep);
  EXPECT_EQ(o.loop.rate_hz, 1000.0);
  EXPECT_EQ(o.duration_s, 10.0);
  EXPECT_EQ(o.loop.ticks, 10000);
  EXPECT_EQ(o.loop.lockstep_timeout_s, 2.0);
  EXPECT_EQ(o.loop.stop_requested, nullptr);
  for (int j = 0; j < kJoints; ++j) {
    EXPECT_EQ(o.drives[j].node_id, j);
    EXPECT_EQ(o.drives[j].mapping.gear_ratio, 1.0);
    EXPECT_EQ(o.drives[j].mapping.direction, 1);
    EXPECT_EQ(o.drives[j].mapping.zero_offset_rev, 0.0);
  }
  EXPECT_STREQ(controller_name(o.controller_kind), "asmc");
  EXPECT_EQ(o.controller_kind, ControllerKind::kAsmc);
  EXPECT_EQ(o.precision, learned::Precision::kF32);
  EXPECT_EQ(o.nn_input, NetInput::kMeasuredReference);
  EXPECT_EQ(o.trajectories, (std::vector<std::string>{"sines:1"}));
  EXPECT_EQ(o.tau_max[0], 350.0);
  EXPECT_EQ(o.tau_max[1], 150.0);
  EXPECT_EQ(o.encoder_stale_ticks, 3);
  EXPECT_EQ(o.heartbeat_timeout_s, 0.25);
  EXPECT_EQ(o.tracking_limit_rad, 0.35);
  EXPECT_TRUE(o.autostart);
  EXPECT_EQ(o.arm_timeout_s, 5.0);
  EXPECT_EQ(o.publisher.lcm_url, "udpm://239.255.76.67:7667?ttl=0");
  EXPECT_EQ(o.publisher.status_decimation, 10);
  EXPECT_EQ(o.publisher.trace_csv, "");
  EXPECT_EQ(o.publisher.rate_hz, 1000.0);
  EXPECT_EQ(o.stats_json, "");
  EXPECT_EQ(o.telemetry_capacity, 0u);
  EXPECT_EQ(o.sched_fifo_priority, 0);
  EXPECT_FALSE(o.mlockall);
  EXPECT_EQ(o.cpu, -1);
}

TEST(FirmwareOptions, LockstepBusyPollsTheBusAndRealtimeDoesNot) {
  EXPECT_EQ(parse({}).bus.busy_poll_ns, io::kLockstepBusyPollNs);
  EXPECT_EQ(parse({"--clock", "lockstep"}).bus.busy_poll_ns, io::kLockstepBusyPollNs);
  const FirmwareOptions realtime = parse({"--clock", "realtime"});
  EXPECT_EQ(realtime.loop.clock, ClockMode::kRealtime);
  EXPECT_EQ(realtime.bus.busy_poll_ns, 0);
}

TEST(FirmwareOptions, EveryFlagReachesItsField) {
  const FirmwareOptions o = parse({"--bus", "udp://239.1.2.3:5000",
                                   "--clock", "realtime",
                                   "--rate", "2000",
                                   "--duration", "0.0105",
                                   "--lockstep-timeout", "0.5",
                                   "--nodes", "5,12",
                                   "--gear", "20,7.5",
                                   "--direction", "-1,1",
                                   "--zero-offset", "0.25,-3",
                                   "--controller", "gru+asmc",
                                   "--precision", "s8",
                                   "--nn-input", "desired",
                                   "--trajectory", "sines:4",
                                   "--trajectory", "path.csv",
                                   "--tau-max", "100,40",
                                   "--encoder-stale-ticks", "5",
                                   "--heartbeat-timeout", "0.5",
                                   "--tracking-limit", "0.2",
                                   "--no-autostart",
                                   "--arm-timeout", "1.5",
                                   "--lcm-url", "udpm://239.255.76.67:7700?ttl=0",
                                   "--status-decimation", "0",
                                   "--trace-csv", "/tmp/trace.csv",
                                   "--stats-json", "/tmp/stats.json",
                                   "--telemetry-capacity", "4096",
                                   "--sched-fifo", "80",
                                   "--mlockall",
                                   "--cpu", "1"});
  EXPECT_EQ(o.bus.kind, io::BusKind::kUdp);
  EXPECT_EQ(o.bus.group, "239.1.2.3");
  EXPECT_EQ(o.bus.port, 5000);
  EXPECT_EQ(o.loop.clock, ClockMode::kRealtime);
  EXPECT_EQ(o.loop.rate_hz, 2000.0);
  EXPECT_EQ(o.duration_s, 0.0105);
  EXPECT_EQ(o.loop.ticks, 21) << "duration * rate, rounded";
  EXPECT_EQ(o.loop.lockstep_timeout_s, 0.5);
  EXPECT_EQ(o.drives[0].node_id, 5);
  EXPECT_EQ(o.drives[1].node_id, 12);
  EXPECT_EQ(o.drives[0].mapping.gear_ratio, 20.0);
  EXPECT_EQ(o.drives[1].mapping.gear_ratio, 7.5);
  EXPECT_EQ(o.drives[0].mapping.direction, -1);
  EXPECT_EQ(o.drives[1].mapping.direction, 1);
  EXPECT_EQ(o.drives[0].mapping.zero_offset_rev, 0.25);
  EXPECT_EQ(o.drives[1].mapping.zero_offset_rev, -3.0);
  EXPECT_STREQ(controller_name(o.controller_kind), "gru+asmc");
  EXPECT_EQ(o.controller_kind, ControllerKind::kGruAsmc);
  EXPECT_EQ(o.precision, learned::Precision::kS8);
  EXPECT_EQ(o.nn_input, NetInput::kDesired);
  EXPECT_EQ(o.trajectories, (std::vector<std::string>{"sines:4", "path.csv"}));
  EXPECT_EQ(o.tau_max[0], 100.0);
  EXPECT_EQ(o.tau_max[1], 40.0);
  EXPECT_EQ(o.encoder_stale_ticks, 5);
  EXPECT_EQ(o.heartbeat_timeout_s, 0.5);
  EXPECT_EQ(o.tracking_limit_rad, 0.2);
  EXPECT_FALSE(o.autostart);
  EXPECT_EQ(o.arm_timeout_s, 1.5);
  EXPECT_EQ(o.publisher.lcm_url, "udpm://239.255.76.67:7700?ttl=0");
  EXPECT_EQ(o.publisher.status_decimation, 0);
  EXPECT_EQ(o.publisher.trace_csv, "/tmp/trace.csv");
  EXPECT_EQ(o.publisher.rate_hz, 2000.0) << "the publisher learns the loop rate";
  EXPECT_EQ(o.stats_json, "/tmp/stats.json");
  EXPECT_EQ(o.telemetry_capacity, 4096u);
  EXPECT_EQ(o.sched_fifo_priority, 80);
  EXPECT_TRUE(o.mlockall);
  EXPECT_EQ(o.cpu, 1);
}

TEST(FirmwareOptions, EveryControllerNameMapsToItsKindAndBack) {
  const std::pair<const char*, ControllerKind> names[] = {
      {"none", ControllerKind::kNone},          {"asmc", ControllerKind::kAsmc},
      {"lstm", ControllerKind::kLstm},          {"gru", ControllerKind::kGru},
      {"lstm+asmc", ControllerKind::kLstmAsmc}, {"gru+asmc", ControllerKind::kGruAsmc}};
  for (const auto& [name, kind] : names) {
    EXPECT_EQ(parse({"--controller", name}).controller_kind, kind) << name;
    EXPECT_STREQ(controller_name(kind), name);
  }
  EXPECT_EQ(parse({"--nn-input", "measured"}).nn_input, NetInput::kMeasuredReference);
  EXPECT_STREQ(nn_input_name(NetInput::kDesired), "desired");
  EXPECT_EQ(parse({"--precision", "f32"}).precision, learned::Precision::kF32);
}

TEST(FirmwareOptions, SocketCanBus) {
  const FirmwareOptions o = parse({"--bus", "socketcan://vcan3"});
  EXPECT_EQ(o.bus.kind, io::BusKind::kSocketCan);
  EXPECT_EQ(o.bus.interface, "vcan3");
}

TEST(FirmwareOptions, UsageListsEveryFlag) {
  const std::string usage = FirmwareOptions::usage();
  for (const char* flag : {"--bus", "--clock", "--rate", "--duration", "--nodes", "--gear", "--direction",
                           "--zero-offset", "--controller", "--precision", "--nn-input", "--trajectory", "--tau-max", "--encoder-stale-ticks",
                           "--heartbeat-timeout", "--tracking-limit", "--no-autostart", "--arm-timeout",
                           "--lcm-url", "--status-decimation", "--trace-csv", "--stats-json",
                           "--telemetry-capacity", "--sched-fifo", "--mlockall", "--cpu", "--lockstep-timeout"}) {
    EXPECT_NE(usage.find(flag), std::string::npos) << flag;
  }
}

// ---- validation: one bad command line each, and the flag its error must name.

struct BadCommandLine {
  std::vector<std::string> args;
  std::string must_mention;
};

void PrintTo(const BadCommandLine& c, std::ostream* os) {
  for (const std::string& a : c.args) *os << a << ' ';
}

class FirmwareOptionsRejects : public ::testing::TestWithParam<BadCommandLine> {};

TEST_P(FirmwareOptionsRejects, NamingTheFlag) {
  const BadCommandLine& c = GetParam();
  try {
    parse(c.args);
    FAIL() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(c.must_mention), std::string::npos)
        << "error '" << e.what() << "' does not mention '" << c.must_mention << "'";
  }
}

INSTANTIATE_TEST_SUITE_P(
    BadValues, FirmwareOptionsRejects,
    ::testing::Values(
        BadCommandLine{{"--clock", "fast"}, "--clock"},
        BadCommandLine{{"--clock", "fast"}, "'fast'"},
        BadCommandLine{{"--bus", "carrier-pigeon"}, "carrier-pigeon"},
        BadCommandLine{{"--rate", "9.99"}, "--rate"},
        BadCommandLine{{"--rate", "20001"}, "--rate"},
        BadCommandLine{{"--rate", "nan"}, "--rate"},
        BadCommandLine{{"--rate", "fast"}, "--rate"},
        BadCommandLine{{"--duration", "0"}, "--duration"},
        BadCommandLine{{"--duration", "-1"}, "--duration"},
        BadCommandLine{{"--duration", "inf"}, "--duration"},
        BadCommandLine{{"--nodes", "64,1"}, "--nodes"},
        BadCommandLine{{"--nodes", "-1,1"}, "--nodes"},
        BadCommandLine{{"--nodes", "1.5,2"}, "--nodes"},
        BadCommandLine{{"--nodes", "nan,2"}, "--nodes"},
        BadCommandLine{{"--nodes", "3,3"}, "--nodes"},
        BadCommandLine{{"--nodes", "3"}, "--nodes"},
        BadCommandLine{{"--direction", "0,1"}, "--direction"},
        BadCommandLine{{"--direction", "1,2"}, "--direction"},
        BadCommandLine{{"--direction", "1.5,1"}, "--direction"},
        BadCommandLine{{"--direction", "-0.5,1"}, "--direction"},
        BadCommandLine{{"--gear", "0,1"}, "--gear"},
        BadCommandLine{{"--gear", "1,-2"}, "--gear"},
        BadCommandLine{{"--gear", "nan,1"}, "--gear"},
        BadCommandLine{{"--gear", "inf,1"}, "--gear"},
        BadCommandLine{{"--gear", "1,2,3"}, "--gear"},
        BadCommandLine{{"--zero-offset", "inf,0"}, "--zero-offset"},
        BadCommandLine{{"--tau-max", "0,150"}, "--tau-max"},
        BadCommandLine{{"--tau-max", "350,-1"}, "--tau-max"},
        BadCommandLine{{"--tau-max", "nan,150"}, "--tau-max"},
        BadCommandLine{{"--tau-max", "inf,150"}, "--tau-max"},
        BadCommandLine{{"--nodes", "4,1"}, "Sim_Sync"},
        BadCommandLine{{"--heartbeat-timeout", "-0.1"}, "--heartbeat-timeout"},
        BadCommandLine{{"--heartbeat-timeout", "inf"}, "--heartbeat-timeout"},
        BadCommandLine{{"--tracking-limit", "0"}, "--tracking-limit"},
        BadCommandLine{{"--lockstep-timeout", "-2"}, "--lockstep-timeout"},
        BadCommandLine{{"--arm-timeout", "nan"}, "--arm-timeout"},
        BadCommandLine{{"--status-decimation", "-1"}, "--status-decimation"},
        BadCommandLine{{"--controller", "pid"}, "--controller"},
        BadCommandLine{{"--controller", "pid"}, "'pid'"},
        BadCommandLine{{"--controller", "pid"}, "lstm+asmc"},
        BadCommandLine{{"--controller", "LSTM"}, "--controller"},
        BadCommandLine{{"--precision", "f16"}, "--precision"},
        BadCommandLine{{"--precision", "f16"}, "'f16'"},
        BadCommandLine{{"--nn-input", "truth"}, "--nn-input"},
        BadCommandLine{{"--nn-input", "truth"}, "'truth'"},
        BadCommandLine{{"--encoder-stale-ticks", "0"}, "--encoder-stale-ticks"},
        BadCommandLine{{"--encoder-stale-ticks", "2.5"}, "--encoder-stale-ticks"},
        BadCommandLine{{"--telemetry-capacity", "-1"}, "--telemetry-capacity"},
        BadCommandLine{{"--cpu", "one"}, "--cpu"},
        BadCommandLine{{"--mlockall=yes"}, "--mlockall"},
        BadCommandLine{{"--no-autostart", "now"}, "--no-autostart"},
        BadCommandLine{{"--rte", "1000"}, "unknown flag --rte"},
        BadCommandLine{{"--rate"}, "--rate"}));

}  // namespace
}  // namespace armloop::app
