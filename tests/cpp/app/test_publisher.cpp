// Publisher over real LCM (a private udpm port): telemetry records reach the
// trace CSV and ARMLOOP_STATUS (decimated, decoded as arm_status_t);
// ARMLOOP_COMMAND reaches the mailbox and garbage there posts nothing;
// anything at all on ARMLOOP_ESTOP posts an e-stop.
#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "armloop/app/publisher.hpp"
#include "armloop_msgs/arm_status_t.hpp"
#include "armloop_msgs/estop_t.hpp"
#include "armloop_msgs/operator_command_t.hpp"
#include "lcm_test_env.hpp"

namespace armloop::app {
namespace {

using testing::handle_until;
using testing::wait_until;
using Command = armloop_msgs::operator_command_t;

// A record whose every field is distinct and derived from `tick`.
TelemetryRecord<2> record(int64_t tick) {
  TelemetryRecord<2> r;
  const double k = static_cast<double>(tick);
  r.tick = tick;
  r.monotonic_ns = static_cast<int64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
          .count());
  r.sync_step = static_cast<uint32_t>(100 + tick);
  r.t_s = 0.001 * k;
  r.q = {0.1 * k, -0.2};
  r.dq = {0.3, -0.4 * k};
  r.q_desired = {0.5, 0.6 + k};
  r.dq_desired = {-0.7, 0.8};
  r.tau = {12.5 * k, -3.25};
  r.sliding = {1e-3, -2e-3 * k};
  r.tau_nn = {20.25 + k, -7.5};
  r.faults = 0x41;
  r.warnings = 1;
  r.nn_fallback = 1;
  r.mode = 2;
  r.controller = 1;
  r.saturated_mask = 2;
  r.rx_ns = 1500;
  r.control_ns = 2500;
  r.tx_ns = 500;
  r.nn_ns = 2000;
  r.compute_ns = 4500;
  r.deadline_misses = 3 + tick;
  r.rx_bad = 7;
  return r;
}

std::vector<std::string> split(const std::string& line, char sep = ',') {
  std::vector<std::string> out;
  std::stringstream ss(line);
  for (std::string cell; std::getline(ss, cell, sep);) out.push_back(cell);
  return out;
}

void collect_status(const lcm::ReceiveBuffer*, const std::string&, const armloop_msgs::arm_status_t* msg,
                    std::vector<armloop_msgs::arm_status_t>* out) {
  out->push_back(*msg);
}

class PublisherTest : public ::testing::Test {
 protected:
  void SetUp() override {
    config.lcm_url = testing::private_lcm_url();
    const std::string why = testing::lcm_unavailable(config.lcm_url);
    if (!why.empty()) GTEST_SKIP() << why;
    config.status_decimation = 0;
  }
  void TearDown() override {
    publisher.reset();
    if (!config.trace_csv.empty()) std::filesystem::remove(config.trace_csv);
  }

  std::string temp_file(const std::string& name) const {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    return (std::filesystem::temp_directory_path() /
            ("armloop_app_" + std::string(info->name()) + "_" + std::to_string(::getpid()) + "_" + name))
        .string();
  }
  void start() {
    publisher = std::make_unique<Publisher<2>>(config, queue, mailbox);
    publisher->start();
  }
  // Publishes on the firmware's LCM URL from a client of its own.
  lcm::LCM& client() {
    if (!client_) client_ = std::make_unique<lcm::LCM>(config.lcm_url);
    return *client_;
  }
  void send_command(int8_t command, int8_t controller = 0, int32_t trajectory_index = 0) {
    Command msg;
    msg.utime = 0;
    msg.command = command;
    msg.controller = controller;
    msg.trajectory_index = trajectory_index;
    ASSERT_EQ(client().publish(kCommandChannel, &msg), 0);
  }
  const PublisherCounters& counters() const { return publisher->counters(); }

  PublisherConfig config;
  SpscQueue<TelemetryRecord<2>> queue{64};
  SpscQueue<TelemetryRecord<2>> small_queue{16};
  OperatorMailbox mailbox;
  std::unique_ptr<Publisher<2>> publisher;

 private:
  std::unique_ptr<lcm::LCM> client_;
};

bool is_empty(const OperatorRequest& r) {
  return !r.estop && !r.start && !r.stop && !r.clear_faults && r.select_trajectory == -1 &&
         r.set_controller == -1;
}

TEST_F(PublisherTest, TraceCsvHasTheHeaderAndOneRowPerRecord) {
  config.trace_csv = temp_file("trace.csv");
  start();
  constexpr int kRecords = 5;
  for (int k = 0; k < kRecords; ++k) ASSERT_TRUE(queue.push(record(k)));
  ASSERT_TRUE(wait_until([&] { return counters().records_written.load() == kRecords; }))
      << "the running publisher drains the queue";
  publisher->stop();

  std::ifstream in(config.trace_csv);
  std::string header;
  ASSERT_TRUE(std::getline(in, header));
  EXPECT_EQ(header,
            "tick,sync_step,t,q1,q2,dq1,dq2,qd1,qd2,dqd1,dqd2,tau1,tau2,s1,s2,tau_nn1,tau_nn2,faults,"
            "warnings,nn_fallback,mode,controller,saturated,rx_us,control_us,nn_us,tx_us,compute_us,"
            "deadline_misses,rx_bad");
  const size_t columns = split(header).size();
  std::vector<std::vector<std::string>> rows;
  for (std::string line; std::getline(in, line);) rows.push_back(split(line));
  ASSERT_EQ(rows.size(), static_cast<size_t>(kRecords));

  for (int k = 0; k < kRecords; ++k) {
    const auto& row = rows[k];
    ASSERT_EQ(row.size(), columns) << "row " << k;
    const TelemetryRecord<2> r = record(k);
    auto num = [&](int col) { return std::stod(row[col]); };
    EXPECT_EQ(num(0), r.tick);
    EXPECT_EQ(num(1), r.sync_step);
    EXPECT_NEAR(num(2), r.t_s, 1e-6);
    const std::array<const std::array<double, 2>*, 7> vectors = {&r.q,   &r.dq,      &r.q_desired, &r.dq_desired,
                                                                  &r.tau, &r.sliding, &r.tau_nn};
    for (size_t v = 0; v < vectors.size(); ++v) {
      for (int j = 0; j < 2; ++j) {
        const double expected = (*vectors[v])[j];
        EXPECT_NEAR(num(3 + 2 * static_cast<int>(v) + j), expected, 1e-8 * (1.0 + std::abs(expected)))
            << "row " << k << " column " << 3 + 2 * v + j;
      }
    }
    EXPECT_EQ(num(17), r.faults);
    EXPECT_EQ(num(18), r.warnings);
    EXPECT_EQ(num(19), r.nn_fallback);
    EXPECT_EQ(num(20), r.mode);
    EXPECT_EQ(num(21), r.controller);
    EXPECT_EQ(num(22), r.saturated_mask);
    EXPECT_DOUBLE_EQ(num(23), 1.5) << "rx in microseconds";
    EXPECT_DOUBLE_EQ(num(24), 2.5);
    EXPECT_DOUBLE_EQ(num(25), 2.0) << "nn in microseconds";
    EXPECT_DOUBLE_EQ(num(26), 0.5);
    EXPECT_DOUBLE_EQ(num(27), 4.5);
    EXPECT_EQ(num(28), r.deadline_misses);
    EXPECT_EQ(num(29), r.rx_bad);
  }
}

TEST_F(PublisherTest, StopDrainsWhatIsLeftInTheQueue) {
  config.trace_csv = temp_file("trace.csv");
  start();
  for (int k = 0; k < 20; ++k) ASSERT_TRUE(queue.push(record(k)));
  publisher->stop();
  EXPECT_EQ(counters().records_written.load(), 20u);
  TelemetryRecord<2> left;
  EXPECT_FALSE(queue.pop(left));
}

TEST_F(PublisherTest, StatusIsPublishedEveryNthTickAndDecodes) {
  lcm::LCM listener(config.lcm_url);
  std::vector<armloop_msgs::arm_status_t> received;
  listener.subscribeFunction(kStatusChannel, &collect_status, &received);

  for (int k = 0; k < 20; ++k) small_queue.push(record(k));  // the last 4 are dropped
  ASSERT_EQ(small_queue.dropped(), 4u);
  config.status_decimation = 4;
  publisher = std::make_unique<Publisher<2>>(config, small_queue, mailbox);
  publisher->start();

  ASSERT_TRUE(handle_until(listener, [&] { return received.size() >= 4; })) << received.size() << " received";
  // Counted just after each publish, so possibly after the listener has the message.
  EXPECT_TRUE(wait_until([&] { return counters().status_published.load() == 4; }))
      << counters().status_published.load() << " counted";
  const auto now_us = std::chrono::duration_cast<std::chrono::microseconds>(
                          std::chrono::system_clock::now().time_since_epoch())
                          .count();
  for (size_t i = 0; i < received.size(); ++i) {
    const armloop_msgs::arm_status_t& m = received[i];
    const TelemetryRecord<2> r = record(static_cast<int64_t>(4 * i));
    EXPECT_EQ(m.tick, r.tick) << "ticks 0, 4, 8, 12";
    EXPECT_DOUBLE_EQ(m.t_s, r.t_s);
    ASSERT_EQ(m.num_joints, 2);
    ASSERT_EQ(m.q.size(), 2u);
    for (int j = 0; j < 2; ++j) {
      EXPECT_EQ(m.q[j], r.q[j]);
      EXPECT_EQ(m.dq[j], r.dq[j]);
      EXPECT_EQ(m.q_desired[j], r.q_desired[j]);
      EXPECT_EQ(m.dq_desired[j], r.dq_desired[j]);
      EXPECT_EQ(m.tau_command[j], r.tau[j]);
      EXPECT_EQ(m.sliding[j], r.sliding[j]);
      ASSERT_EQ(m.tau_nn.size(), 2u);
      EXPECT_EQ(m.tau_nn[j], r.tau_nn[j]);
    }
    EXPECT_EQ(m.mode, r.mode);
    EXPECT_EQ(m.controller, r.controller);
    EXPECT_EQ(m.faults, static_cast<int32_t>(r.faults));
    EXPECT_EQ(m.warnings, static_cast<int32_t>(r.warnings));
    EXPECT_FLOAT_EQ(m.tick_compute_us, 4.5f);
    EXPECT_EQ(m.deadline_misses, r.deadline_misses);
    EXPECT_EQ(m.rx_malformed, static_cast<int64_t>(r.rx_bad));
    EXPECT_EQ(m.telemetry_dropped, 4);
    // Loop timestamps are monotonic; utime is wall-clock time of the tick.
    EXPECT_LT(std::abs(m.utime - now_us), 10'000'000) << "utime is not mapped to the epoch";
  }
}

TEST_F(PublisherTest, EveryOperatorCommandReachesTheMailbox) {
  start();
  uint64_t expected_commands = 0;
  auto deliver = [&](int8_t command, int8_t controller, int32_t index) {
    send_command(command, controller, index);
    ++expected_commands;
    EXPECT_TRUE(wait_until([&] { return counters().commands.load() == expected_commands; }))
        << "command " << int{command} << " did not arrive";
    return mailbox.take();
  };

  OperatorRequest r = deliver(Command::CMD_START, 0, 0);
  EXPECT_TRUE(r.start);
  r.start = false;
  EXPECT_TRUE(is_empty(r));

  r = deliver(Command::CMD_STOP, 0, 0);
  EXPECT_TRUE(r.stop);
  r.stop = false;
  EXPECT_TRUE(is_empty(r));

  r = deliver(Command::CMD_CLEAR_FAULTS, 0, 0);
  EXPECT_TRUE(r.clear_faults);
  r.clear_faults = false;
  EXPECT_TRUE(is_empty(r));

  r = deliver(Command::CMD_SET_CONTROLLER, armloop_msgs::arm_status_t::CONTROLLER_NONE, 0);
  EXPECT_EQ(r.set_controller, 0);
  r.set_controller = -1;
  EXPECT_TRUE(is_empty(r));

  r = deliver(Command::CMD_SELECT_TRAJECTORY, 0, 3);
  EXPECT_EQ(r.select_trajectory, 3);
  r.select_trajectory = -1;
  EXPECT_TRUE(is_empty(r));

  EXPECT_EQ(counters().bad_messages.load(), 0u);
  EXPECT_EQ(counters().estops.load(), 0u);
}

TEST_F(PublisherTest, UnknownCommandIsCountedAndPostsNothing) {
  start();
  send_command(99);
  ASSERT_TRUE(wait_until([&] { return counters().bad_messages.load() == 1; }));
  EXPECT_EQ(counters().commands.load(), 0u);
  EXPECT_TRUE(is_empty(mailbox.take()));
}

TEST_F(PublisherTest, GarbageOnTheCommandChannelIsCountedAndPostsNothing) {
  start();
  const uint8_t garbage[] = {0xDE, 0xAD, 0xBE, 0xEF, 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07, 0x08, 0x09};
  ASSERT_EQ(client().publish(kCommandChannel, garbage, sizeof garbage), 0);
  armloop_msgs::estop_t wrong_type;  // decodes, but not as an operator_command_t
  wrong_type.utime = 0;
  wrong_type.source = "test";
  wrong_type.reason = "wrong channel";
  ASSERT_EQ(client().publish(kCommandChannel, &wrong_type), 0);
  ASSERT_EQ(client().publish(kCommandChannel, garbage, 0), 0);  // empty

  ASSERT_TRUE(wait_until([&] { return counters().bad_messages.load() == 3; }))
      << counters().bad_messages.load() << " bad messages counted";
  EXPECT_EQ(counters().commands.load(), 0u);
  EXPECT_EQ(counters().estops.load(), 0u);
  EXPECT_TRUE(is_empty(mailbox.take()));
}

TEST_F(PublisherTest, AnEstopMessagePostsAnEstop) {
  start();
  armloop_msgs::estop_t msg;
  msg.utime = 0;
  msg.source = "operator";
  msg.reason = "test";
  ASSERT_EQ(client().publish(kEstopChannel, &msg), 0);
  ASSERT_TRUE(wait_until([&] { return counters().estops.load() == 1; }));
  const OperatorRequest r = mailbox.take();
  EXPECT_TRUE(r.estop);
  EXPECT_EQ(counters().bad_messages.load(), 0u);
}

TEST_F(PublisherTest, GarbageOnTheEstopChannelStillPostsAnEstop) {
  start();
  const uint8_t garbage[] = {0x00, 0x11, 0x22};
  ASSERT_EQ(client().publish(kEstopChannel, garbage, sizeof garbage), 0);
  ASSERT_TRUE(wait_until([&] { return counters().estops.load() == 1; }));
  EXPECT_TRUE(mailbox.take().estop) << "fail-safe: a broken e-stop client still stops the arm";
  EXPECT_EQ(counters().bad_messages.load(), 1u) << "and it is counted as undecodable";
}

TEST(PublisherSetUp, UnwritableTraceFileIsNamedInTheError) {
  PublisherConfig config;
  config.lcm_url = testing::private_lcm_url();
  if (const std::string why = testing::lcm_unavailable(config.lcm_url); !why.empty()) GTEST_SKIP() << why;
  config.trace_csv = "/nonexistent-dir/trace.csv";
  SpscQueue<TelemetryRecord<2>> queue(4);
  OperatorMailbox mailbox;
  try {
    Publisher<2> publisher(config, queue, mailbox);
    FAIL() << "opened " << config.trace_csv;
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent-dir/trace.csv"), std::string::npos) << e.what();
  }
}

TEST(PublisherSetUp, BadLcmUrlIsNamedInTheError) {
  PublisherConfig config;
  config.lcm_url = "nosuchprovider://nowhere";
  SpscQueue<TelemetryRecord<2>> queue(4);
  OperatorMailbox mailbox;
  try {
    Publisher<2> publisher(config, queue, mailbox);
    FAIL() << "opened " << config.lcm_url;
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("nosuchprovider://nowhere"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace armloop::app
