// UdpCanBus endpoints talking over real multicast sockets in one process.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "armloop/io/can_bus.hpp"
#include "armloop/io/udp_can_wire.hpp"
#include "can_frames.hpp"
#include "malloc_guard.hpp"
#include "multicast_test_env.hpp"
#include "python_can_datagrams.hpp"

namespace armloop::io {
namespace {

using namespace std::chrono_literals;
using armloop::testing::make_frame;
using armloop::testing::receive_within;
using armloop::testing::same;

// Nothing arrives within `quiet` (long enough for loopback delivery).
bool stays_quiet(CanBus& bus, std::chrono::milliseconds quiet = 200ms) {
  CanFrame ignored;
  return !receive_within(bus, ignored, quiet);
}

// A plain UDP socket that writes raw datagrams to the bus, as a foreign or
// broken peer would.
class RawSender {
 public:
  explicit RawSender(const BusConfig& config) : fd_(::socket(AF_INET, SOCK_DGRAM, 0)) {
    in_addr loopback{};
    ::inet_pton(AF_INET, "127.0.0.1", &loopback);
    ::setsockopt(fd_, IPPROTO_IP, IP_MULTICAST_IF, &loopback, sizeof loopback);
    destination_.sin_family = AF_INET;
    destination_.sin_port = htons(config.port);
    ::inet_pton(AF_INET, config.group.c_str(), &destination_.sin_addr);
  }
  ~RawSender() { ::close(fd_); }
  RawSender(const RawSender&) = delete;
  RawSender& operator=(const RawSender&) = delete;

  void send(const std::vector<uint8_t>& bytes) {
    ASSERT_EQ(::sendto(fd_, bytes.data(), bytes.size(), 0, reinterpret_cast<const sockaddr*>(&destination_),
                       sizeof destination_),
              static_cast<ssize_t>(bytes.size()));
  }

 private:
  int fd_;
  sockaddr_in destination_{};
};

std::vector<uint8_t> from_hex(const char* hex) {
  std::vector<uint8_t> out;
  for (size_t i = 0; hex[i] != '\0' && hex[i + 1] != '\0'; i += 2) {
    out.push_back(static_cast<uint8_t>(std::stoi(std::string(hex + i, 2), nullptr, 16)));
  }
  return out;
}

class UdpCanBusTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string why;
    if (!test_env::multicast_on_loopback(&why)) GTEST_SKIP() << why;
    config_ = test_env::private_bus_config();
    a_ = open_can_bus(config_);
    b_ = open_can_bus(config_);
  }

  BusConfig config_;
  std::unique_ptr<CanBus> a_;
  std::unique_ptr<CanBus> b_;
};

TEST_F(UdpCanBusTest, ExchangesFramesBothWays) {
  CanFrame remote;
  remote.id = 0x001;
  remote.dlc = 8;
  remote.is_remote = true;
  const std::vector<CanFrame> sent = {make_frame(0x029, {0, 0, 0xC0, 0x3F, 0, 0, 0x10, 0xC0}), remote,
                                      make_frame(0x18DAF110, {1, 2, 3}, true), make_frame(0x080, {})};
  for (const CanFrame& f : sent) ASSERT_EQ(a_->send(f), SendStatus::kOk);
  for (const CanFrame& expected : sent) {
    CanFrame got;
    ASSERT_TRUE(receive_within(*b_, got)) << "frame " << expected.id << " never arrived";
    EXPECT_TRUE(same(got, expected)) << got.id;
  }
  ASSERT_EQ(b_->send(make_frame(0x7FF, {9})), SendStatus::kOk);
  CanFrame back;
  ASSERT_TRUE(receive_within(*a_, back));
  EXPECT_TRUE(same(back, make_frame(0x7FF, {9})));

  EXPECT_EQ(a_->counters().tx_frames, 4u);
  EXPECT_EQ(a_->counters().tx_data_bytes, 8u + 8u + 3u + 0u);
  EXPECT_EQ(b_->counters().rx_frames, 4u);
  EXPECT_EQ(a_->counters().rx_frames, 1u);
  EXPECT_EQ(a_->describe(), "udp://" + config_.group + ":" + std::to_string(config_.port));
}

TEST_F(UdpCanBusTest, NeverReceivesItsOwnFrames) {
  ASSERT_EQ(a_->send(make_frame(0x123, {1})), SendStatus::kOk);
  CanFrame got;
  ASSERT_TRUE(receive_within(*b_, got));  // it did go out on the bus ...
  EXPECT_TRUE(stays_quiet(*a_));          // ... but not back to its sender
  EXPECT_EQ(a_->counters().rx_frames, 0u);
  EXPECT_EQ(a_->counters().rx_malformed, 0u);
}

TEST_F(UdpCanBusTest, EveryOtherEndpointSeesEveryFrame) {
  const auto c = open_can_bus(config_);
  ASSERT_EQ(a_->send(make_frame(0x0A, {0xA})), SendStatus::kOk);
  ASSERT_EQ(b_->send(make_frame(0x0B, {0xB})), SendStatus::kOk);
  CanFrame first;
  CanFrame second;
  ASSERT_TRUE(receive_within(*c, first));
  ASSERT_TRUE(receive_within(*c, second));
  EXPECT_EQ(first.id + second.id, 0x0Au + 0x0Bu);
}

TEST_F(UdpCanBusTest, FiltersMatchLikeSocketCan) {
  // Only 11-bit data frames with id 0x029.
  b_->set_filters({CanFilter{0x029, kCanSffMask | kCanEffFlag | kCanRtrFlag}});
  CanFrame rtr = make_frame(0x029, {});
  rtr.is_remote = true;
  CanFrame error = make_frame(0x004, {0, 4, 0, 0, 0, 0, 0, 0});
  error.is_error = true;
  for (const CanFrame& f : {make_frame(0x02A, {1}), rtr, make_frame(0x029, {2}, true), error,
                            make_frame(0x029, {3})}) {
    ASSERT_EQ(a_->send(f), SendStatus::kOk);
  }
  CanFrame got;
  ASSERT_TRUE(receive_within(*b_, got));
  EXPECT_TRUE(got.is_error) << "error frames bypass the filters";
  ASSERT_TRUE(receive_within(*b_, got));
  EXPECT_TRUE(same(got, make_frame(0x029, {3})));
  EXPECT_TRUE(stays_quiet(*b_));
  EXPECT_EQ(b_->counters().rx_filtered, 3u);
  EXPECT_EQ(b_->counters().rx_frames, 2u);
  EXPECT_EQ(b_->counters().rx_error_frames, 1u);

  b_->set_filters({});  // accept everything again
  ASSERT_EQ(a_->send(make_frame(0x02A, {1})), SendStatus::kOk);
  ASSERT_TRUE(receive_within(*b_, got));
  EXPECT_EQ(got.id, 0x02Au);
}

TEST_F(UdpCanBusTest, GarbageIsCountedAndSkipped) {
  RawSender raw(config_);
  raw.send({0xC1, 0xDE, 0xAD});                                     // not msgpack
  raw.send(from_hex(test_data::kCanFd));                            // CAN FD
  auto truncated = from_hex(test_data::kEncoderEstimates);
  truncated.resize(truncated.size() / 2);
  raw.send(truncated);                                              // cut short
  raw.send(std::vector<uint8_t>(5000, 0x90));                       // larger than any datagram we read
  raw.send(from_hex(test_data::kEncoderEstimates));                 // python-can's bytes: valid
  ASSERT_EQ(a_->send(make_frame(0x042, {4})), SendStatus::kOk);

  CanFrame got;
  ASSERT_TRUE(receive_within(*b_, got));
  EXPECT_TRUE(same(got, make_frame(0x029, {0, 0, 0xC0, 0x3F, 0, 0, 0x10, 0xC0})));
  ASSERT_TRUE(receive_within(*b_, got));
  EXPECT_TRUE(same(got, make_frame(0x042, {4})));
  EXPECT_EQ(b_->counters().rx_malformed, 4u);
  EXPECT_EQ(b_->counters().rx_frames, 2u);
}

TEST_F(UdpCanBusTest, RefusesInvalidFramesWithoutSending) {
  CanFrame too_long = make_frame(0x1, {});
  too_long.dlc = 9;
  EXPECT_EQ(a_->send(too_long), SendStatus::kInvalid);
  EXPECT_EQ(a_->send(make_frame(0x800, {})), SendStatus::kInvalid);
  EXPECT_EQ(a_->counters().tx_failed, 2u);
  EXPECT_EQ(a_->counters().tx_frames, 0u);
  EXPECT_TRUE(stays_quiet(*b_));
}

TEST_F(UdpCanBusTest, WaitReadableTimesOutAndWakesUp) {
  const auto start = std::chrono::steady_clock::now();
  EXPECT_FALSE(b_->wait_readable(50ms));
  EXPECT_GE(std::chrono::steady_clock::now() - start, 45ms);
  ASSERT_EQ(a_->send(make_frame(0x1, {})), SendStatus::kOk);
  EXPECT_TRUE(b_->wait_readable(2s));
  CanFrame got;
  EXPECT_EQ(b_->receive(got), ReceiveStatus::kFrame);
  EXPECT_EQ(b_->receive(got), ReceiveStatus::kEmpty);
}

TEST_F(UdpCanBusTest, SendAndReceiveDoNotAllocate) {
  constexpr int kFrames = 200;
  const CanFrame frame = make_frame(0x029, {1, 2});  // make_frame's vector allocates: outside the guard
  int received = 0;
  {
    armloop::testing::MallocGuard guard;
    for (int i = 0; i < kFrames; ++i) {
      ASSERT_EQ(a_->send(frame), SendStatus::kOk);
      CanFrame got;
      while (b_->receive(got) == ReceiveStatus::kFrame) ++received;
    }
    const auto deadline = std::chrono::steady_clock::now() + 2s;
    CanFrame got;
    while (received < kFrames && std::chrono::steady_clock::now() < deadline) {
      if (b_->wait_readable(10ms)) {
        while (b_->receive(got) == ReceiveStatus::kFrame) ++received;
      }
    }
    EXPECT_EQ(guard.allocations(), 0u);
  }
  EXPECT_EQ(received, kFrames);
}

// ---- set-up errors (no multicast needed)

std::string open_error(const BusConfig& config) {
  try {
    open_can_bus(config);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST(UdpCanBusSetup, ErrorsNameTheBusAndTheCause) {
  BusConfig not_multicast = test_env::private_bus_config();
  not_multicast.group = "10.1.2.3";
  const std::string e1 = open_error(not_multicast);
  EXPECT_NE(e1.find("UDP CAN bus 10.1.2.3:43114"), std::string::npos) << e1;
  EXPECT_NE(e1.find("not an IPv4 multicast group"), std::string::npos) << e1;

  BusConfig foreign_interface = test_env::private_bus_config();
  foreign_interface.interface_address = "192.0.2.123";  // TEST-NET-1: on no interface here
  const std::string e2 = open_error(foreign_interface);
  EXPECT_NE(e2.find("UDP CAN bus " + foreign_interface.group), std::string::npos) << e2;
  EXPECT_NE(e2.find("IP_ADD_MEMBERSHIP on 192.0.2.123"), std::string::npos) << e2;
  EXPECT_NE(e2.find(std::strerror(ENODEV)), std::string::npos) << e2;

  BusConfig bad_ttl = test_env::private_bus_config();
  bad_ttl.ttl = 256;
  EXPECT_NE(open_error(bad_ttl).find("ttl 256"), std::string::npos);
}

}  // namespace
}  // namespace armloop::io
