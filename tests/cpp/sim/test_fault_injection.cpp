// --inject specs and the malformed burst: each burst frame must be rejected
// by the real decoder, each for its own reason.
#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "armloop/can/odrive_protocol.hpp"
#include "armloop/sim/fault_injection.hpp"

namespace armloop::sim {
namespace {

TEST(ParseInjection, ReadsEveryKind) {
  Injection i = parse_injection("silence@1.5:1", 2);
  EXPECT_EQ(i.kind, InjectionKind::kSilence);
  EXPECT_EQ(i.time_s, 1.5);
  EXPECT_EQ(i.joint, 1);

  i = parse_injection("nan@0.25:0", 2);
  EXPECT_EQ(i.kind, InjectionKind::kNanPosition);
  EXPECT_EQ(i.count, 1u);
  i = parse_injection("nan@0.25:0:7", 2);
  EXPECT_EQ(i.count, 7u);

  i = parse_injection("axis-error@3:1", 2);
  EXPECT_EQ(i.kind, InjectionKind::kAxisError);
  EXPECT_EQ(i.time_s, 3.0);

  i = parse_injection("malformed@0", 2);
  EXPECT_EQ(i.kind, InjectionKind::kMalformedBurst);
  EXPECT_EQ(i.time_s, 0.0);
}

TEST(ParseInjection, RejectsBadSpecsQuotingThem) {
  const char* bad[] = {"silence",       "bogus@1:0",   "silence@1",     "silence@1:2",
                       "silence@-1:0",  "silence@x:0", "nan@1:0:0",     "nan@1:0:3:4",
                       "malformed@1:0", "axis-error@1:a", "silence@nan:0", "nan@1:0:"};
  for (const char* spec : bad) {
    try {
      parse_injection(spec, 2);
      ADD_FAILURE() << "accepted '" << spec << "'";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(std::string("--inject '") + spec + "'"), std::string::npos)
          << e.what();
    }
  }
}

TEST(MalformedBurst, EveryFrameIsRejectedForItsOwnReason) {
  const auto burst = malformed_burst(2);
  const can::DecodeStatus expected[kMalformedBurstSize] = {
      can::DecodeStatus::kWrongLength,     // encoder estimate, DLC 3
      can::DecodeStatus::kWrongLength,     // heartbeat, DLC 2
      can::DecodeStatus::kExtendedId,      // 29-bit id
      can::DecodeStatus::kUnknownCommand,  // cmd 0x1F
      can::DecodeStatus::kErrorFrame,
  };
  for (int i = 0; i < kMalformedBurstSize; ++i) {
    can::Message msg;
    EXPECT_EQ(can::decode(burst[i], msg), expected[i]) << "frame " << i;
  }
  EXPECT_EQ(burst[0].id, can::make_id(2, can::Cmd::kGetEncoderEstimates));
  EXPECT_EQ(burst[0].dlc, 3);
  EXPECT_EQ(burst[1].id, can::make_id(2, can::Cmd::kHeartbeat));
  EXPECT_EQ(burst[1].dlc, 2);
  EXPECT_EQ(can::cmd_of(burst[3].id), 0x1F);
  EXPECT_EQ(can::node_of(burst[3].id), 2);
}

}  // namespace
}  // namespace armloop::sim
