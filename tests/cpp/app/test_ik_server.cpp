// IkServer::answer: one answer per request's bytes, whatever the bytes are
// (the LCM side is tests/python/test_ik_lcm.py). memq:// keeps LCM in-process.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <vector>

#include "armloop/app/ik_server.hpp"
#include "armloop/ik/solver.hpp"
#include "armloop_msgs/ik_request_t.hpp"
#include "armloop_msgs/ik_result_t.hpp"

namespace armloop::app {
namespace {

using Req = armloop_msgs::ik_request_t;
using Res = armloop_msgs::ik_result_t;
// By value: lcm-gen's in-class constants have no definition to bind a reference to.
constexpr int kConverged = Res::STATUS_CONVERGED;
constexpr int kUnreachable = Res::STATUS_UNREACHABLE;
constexpr int kInvalid = Res::STATUS_INVALID_INPUT;

std::vector<uint8_t> encode(const Req& r) {
  std::vector<uint8_t> b(static_cast<size_t>(r.getEncodedSize()));
  r.encode(b.data(), 0, static_cast<int>(b.size()));
  return b;
}

Req request(int64_t id, int8_t arm, double x, double y, double z) {
  Req r{};
  r.request_id = id;
  r.arm = arm;
  r.target[0] = x;
  r.target[1] = y;
  r.target[2] = z;
  return r;
}

class IkServerTest : public ::testing::Test {
 protected:
  IkServer server{"memq://"};
  Res out;
  void answer(const std::vector<uint8_t>& bytes) { server.answer(bytes.data(), bytes.size(), out); }
};

TEST_F(IkServerTest, SolvesAReachableTsai7Target) {
  Vec<7> q;
  q << 0.3, -0.4, 0.5, -1.0, 0.2, 0.3, 0.0;
  const ik::Vec3 p = ik::fk_position(ik::tsai7_dh(), q);
  answer(encode(request(41, Req::ARM_TSAI7, p.x(), p.y(), p.z())));
  EXPECT_EQ(int{out.status}, kConverged);
  EXPECT_TRUE(out.request_id_known);
  EXPECT_EQ(out.request_id, 41);
  EXPECT_EQ(out.n_joints, 7);
  EXPECT_LT(out.err_m, 1e-4);
  Vec<7> got;
  for (int j = 0; j < 7; ++j) got(j) = out.q[j];
  EXPECT_LT((ik::fk_position(ik::tsai7_dh(), got) - p).norm(), 1e-4);
  EXPECT_EQ(server.counters().converged.load(), 1u);
}

TEST_F(IkServerTest, SolvesTwolinkFromASeed) {
  Req r = request(7, Req::ARM_TWOLINK, 1.2, -0.6, 0.0);
  r.has_seed = true;
  r.n_joints = 2;
  r.seed_q[0] = -1.0;
  r.seed_q[1] = 1.2;
  answer(encode(r));
  EXPECT_EQ(int{out.status}, kConverged);
  EXPECT_EQ(out.n_joints, 2);
  EXPECT_FALSE(out.net_seeded);
  EXPECT_EQ(out.q[2], 0.0);
}

TEST_F(IkServerTest, InvalidRequestsAreAnsweredAsInvalidWithTheirId) {
  Req nan = request(1, Req::ARM_TSAI7, 0.2, std::nan(""), 0.1);
  Req bad_arm = request(2, 42, 0.2, 0.1, 0.1);
  Req mismatch = request(3, Req::ARM_TSAI7, 0.2, 0.1, 0.1);
  mismatch.has_seed = true;
  mismatch.n_joints = 2;
  Req inf_seed = request(4, Req::ARM_TWOLINK, 1.0, 0.5, 0.0);
  inf_seed.has_seed = true;
  inf_seed.n_joints = 2;
  inf_seed.seed_q[1] = INFINITY;
  Req twolink_nan_z = request(5, Req::ARM_TWOLINK, 1.0, 0.5, std::nan(""));
  for (const Req* r : {&nan, &bad_arm, &mismatch, &inf_seed, &twolink_nan_z}) {
    answer(encode(*r));
    EXPECT_EQ(int{out.status}, kInvalid) << r->request_id;
    EXPECT_TRUE(out.request_id_known);
    EXPECT_EQ(out.request_id, r->request_id);
    EXPECT_TRUE(std::isinf(out.err_m));
    EXPECT_EQ(out.iterations, 0);
  }
  EXPECT_EQ(server.counters().invalid.load(), 5u);
  EXPECT_EQ(server.counters().undecodable.load(), 0u);
}

TEST_F(IkServerTest, UndecodableBytesAreAnsweredAndATruncatedRequestKeepsItsId) {
  std::vector<uint8_t> bytes = encode(request(1234567, Req::ARM_TSAI7, 0.2, 0.1, 0.1));
  std::vector<uint8_t> cut(bytes.begin(), bytes.begin() + 30);
  answer(cut);
  EXPECT_EQ(int{out.status}, kInvalid);
  EXPECT_TRUE(out.request_id_known);
  EXPECT_EQ(out.request_id, 1234567);
  std::vector<uint8_t> longer = bytes;
  longer.push_back(0);  // trailing bytes: not this type
  answer(longer);
  EXPECT_EQ(int{out.status}, kInvalid);
  for (const std::vector<uint8_t>& junk : {std::vector<uint8_t>{}, std::vector<uint8_t>{1, 2, 3},
                                           std::vector<uint8_t>(64, 0xff)}) {
    answer(junk);
    EXPECT_EQ(int{out.status}, kInvalid);
    EXPECT_FALSE(out.request_id_known);
  }
  EXPECT_EQ(server.counters().undecodable.load(), 5u);
  EXPECT_EQ(server.counters().requests.load(), 5u);
}

TEST_F(IkServerTest, AnUnreachableTargetGivesAFiniteClosestReach) {
  answer(encode(request(9, Req::ARM_TSAI7, 1.0, 0.2, 0.3)));
  EXPECT_EQ(int{out.status}, kUnreachable);
  EXPECT_TRUE(std::isfinite(out.err_m));
  for (double v : out.q) EXPECT_TRUE(std::isfinite(v));
}

TEST_F(IkServerTest, StartsOnceAndStopsIdempotently) {
  server.start();
  EXPECT_THROW(server.start(), std::logic_error);
  server.stop();
  server.stop();
  server.start();  // a stopped server starts again
  server.stop();
}

}  // namespace
}  // namespace armloop::app
