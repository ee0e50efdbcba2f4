// Choosing a backend from a spec string, and the factory's set-up errors.
#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "armloop/io/can_bus.hpp"

namespace armloop::io {
namespace {

TEST(BusSpec, Defaults) {
  const BusConfig udp = parse_bus_spec("udp");
  EXPECT_EQ(udp.kind, BusKind::kUdp);
  EXPECT_EQ(udp.group, "239.74.163.2");
  EXPECT_EQ(udp.port, 43113);
  EXPECT_EQ(udp.interface_address, "127.0.0.1");
  EXPECT_EQ(udp.ttl, 0);
  const BusConfig can = parse_bus_spec("socketcan");
  EXPECT_EQ(can.kind, BusKind::kSocketCan);
  EXPECT_EQ(can.interface, "vcan0");
}

TEST(BusSpec, Addresses) {
  const BusConfig udp = parse_bus_spec("udp://239.1.2.3:5000");
  EXPECT_EQ(udp.kind, BusKind::kUdp);
  EXPECT_EQ(udp.group, "239.1.2.3");
  EXPECT_EQ(udp.port, 5000);
  const BusConfig can = parse_bus_spec("socketcan://can1");
  EXPECT_EQ(can.kind, BusKind::kSocketCan);
  EXPECT_EQ(can.interface, "can1");
}

TEST(BusSpec, RejectsBadSpecsNamingThem) {
  for (const char* spec : {"", "tcp://1.2.3.4:5", "udp:", "udp://239.1.2.3", "udp://239.1.2.3:",
                           "udp://239.1.2.3:0", "udp://239.1.2.3:65536", "udp://239.1.2.3:12x",
                           "udp://10.0.0.1:5000", "udp://not.an.ip:5000", "socketcan://", "UDP"}) {
    try {
      parse_bus_spec(spec);
      ADD_FAILURE() << "accepted '" << spec << "'";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(std::string("'") + spec + "'"), std::string::npos) << e.what();
    }
  }
}

TEST(BusSpec, SocketCanOpenErrorsSayWhy) {
  BusConfig config = parse_bus_spec("socketcan://armloop_nope0");
  std::string why;
  const bool available = socketcan_available(&why);
  try {
    open_can_bus(config);
    FAIL() << "opened a SocketCAN interface that does not exist";
  } catch (const std::runtime_error& e) {
    const std::string message = e.what();
    if (available) {
      EXPECT_NE(message.find("SocketCAN armloop_nope0"), std::string::npos) << message;
      EXPECT_NE(message.find("no such CAN interface"), std::string::npos) << message;
    } else {
      EXPECT_NE(message.find("SocketCAN: this kernel has no AF_CAN support"), std::string::npos) << message;
      EXPECT_NE(why.find("socket(PF_CAN, SOCK_RAW, CAN_RAW)"), std::string::npos) << why;
    }
  }
}

TEST(BusSpec, SocketCanRejectsOverlongInterfaceNames) {
  BusConfig config = parse_bus_spec("socketcan://a_name_longer_than_ifnamsiz");
  try {
    open_can_bus(config);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("1 to 15 characters"), std::string::npos) << e.what();
  }
}

TEST(CanFrameBits, NominalAndWorstCase) {
  EXPECT_EQ(can_frame_bits_nominal(8), 111u);    // 44 + 64 + 3
  EXPECT_EQ(can_frame_bits_worst_case(8), 135u);  // + floor(97 / 4)
  EXPECT_EQ(can_frame_bits_nominal(0), 47u);
}

}  // namespace
}  // namespace armloop::io
