// The non-real-time side of the firmware: one thread that
//   - drains the telemetry queue: every record to the trace CSV, every
//     `status_decimation`-th as armloop_msgs::arm_status_t on ARMLOOP_STATUS;
//   - receives operator commands (ARMLOOP_COMMAND) and e-stops
//     (ARMLOOP_ESTOP) and posts them to the loop's OperatorMailbox.
// Messages that don't decode as their channel's type are counted and
// dropped; they never reach the loop.
#pragma once

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>

#include "armloop/app/operator_mailbox.hpp"
#include "armloop/app/spsc_queue.hpp"
#include "armloop/app/telemetry.hpp"

namespace lcm {
class LCM;
class ReceiveBuffer;
}  // namespace lcm

namespace armloop::app {

inline constexpr const char* kStatusChannel = "ARMLOOP_STATUS";
inline constexpr const char* kCommandChannel = "ARMLOOP_COMMAND";
inline constexpr const char* kEstopChannel = "ARMLOOP_ESTOP";

struct PublisherConfig {
  std::string lcm_url = "udpm://239.255.76.67:7667?ttl=0";
  int status_decimation = 10;      // publish every Nth tick; 0 = never
  std::string trace_csv;           // empty = no trace
  double rate_hz = 1000.0;
};

struct PublisherCounters {
  std::atomic<uint64_t> status_published{0};
  std::atomic<uint64_t> commands{0};
  std::atomic<uint64_t> estops{0};
  std::atomic<uint64_t> bad_messages{0};   // undecodable / wrong type / unknown command
  std::atomic<uint64_t> records_written{0};
};

template <int N>
class Publisher {
 public:
  // Set-up: opens LCM and the trace file; throws std::runtime_error.
  Publisher(const PublisherConfig& config, SpscQueue<TelemetryRecord<N>>& queue,
            OperatorMailbox& mailbox);
  ~Publisher();

  void start();
  // Drains what is left in the queue, then joins the thread.
  void stop();

  const PublisherCounters& counters() const noexcept { return counters_; }

 private:
  void run();
  void drain();
  void write_trace(const TelemetryRecord<N>& r);
  void publish_status(const TelemetryRecord<N>& r);
  void on_command(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void on_estop(const lcm::ReceiveBuffer* rbuf, const std::string& channel);

  PublisherConfig config_;
  SpscQueue<TelemetryRecord<N>>& queue_;
  OperatorMailbox& mailbox_;
  std::unique_ptr<lcm::LCM> lcm_;
  std::FILE* trace_ = nullptr;
  int64_t realtime_minus_monotonic_ns_ = 0;  // maps loop timestamps to utime
  std::atomic<bool> running_{false};
  std::thread thread_;
  PublisherCounters counters_;
};

}  // namespace armloop::app
