// SpscQueue: how telemetry leaves the loop. FIFO order, power-of-two
// capacity, drops counted (never blocking) when full, index wrap-around,
// and a two-thread stress run where every record is delivered in order or
// counted as dropped.
#include <gtest/gtest.h>

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "armloop/app/spsc_queue.hpp"

namespace armloop::app {
namespace {

// A sequence number and a value derived from it: a torn or stale slot
// copy shows up as a mismatch.
struct Sample {
  uint64_t seq = 0;
  uint64_t check = 0;
};
uint64_t check_of(uint64_t seq) { return seq * 0x9E3779B97F4A7C15ull ^ 0xA5A5A5A5A5A5A5A5ull; }
Sample sample(uint64_t seq) { return Sample{seq, check_of(seq)}; }

TEST(SpscQueue, PopsInTheOrderPushed) {
  SpscQueue<int> q(8);
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(q.push(10 + i));
  int out = 0;
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE(q.pop(out));
    EXPECT_EQ(out, 10 + i);
  }
  EXPECT_FALSE(q.pop(out)) << "empty again";
  EXPECT_EQ(q.dropped(), 0u);
}

TEST(SpscQueue, EmptyPopLeavesTheOutputUntouched) {
  SpscQueue<int> q(4);
  int out = 42;
  EXPECT_FALSE(q.pop(out));
  EXPECT_EQ(out, 42);
}

TEST(SpscQueue, CapacityIsRoundedUpToAPowerOfTwo) {
  EXPECT_EQ(SpscQueue<int>(1).capacity(), 1u);
  EXPECT_EQ(SpscQueue<int>(2).capacity(), 2u);
  EXPECT_EQ(SpscQueue<int>(3).capacity(), 4u);
  EXPECT_EQ(SpscQueue<int>(64).capacity(), 64u);
  EXPECT_EQ(SpscQueue<int>(65).capacity(), 128u);
  EXPECT_EQ(SpscQueue<int>(1000).capacity(), 1024u);
}

TEST(SpscQueue, HoldsExactlyItsRoundedCapacity) {
  SpscQueue<int> q(5);  // rounded to 8
  for (int i = 0; i < 8; ++i) EXPECT_TRUE(q.push(i)) << i;
  EXPECT_FALSE(q.push(8));
}

TEST(SpscQueue, RejectsZeroCapacity) { EXPECT_THROW(SpscQueue<int>(0), std::invalid_argument); }

TEST(SpscQueue, RejectsCapacitiesThatCannotBeRoundedUp) {
  // Above the largest power of two, doubling would wrap to 0 and loop forever.
  const size_t too_large = (std::numeric_limits<size_t>::max() >> 1) + 2;
  try {
    SpscQueue<int> q(too_large);
    FAIL() << "accepted capacity " << too_large;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("power of two"), std::string::npos) << e.what();
  }
  EXPECT_THROW(SpscQueue<int>(std::numeric_limits<size_t>::max()), std::invalid_argument);
}

TEST(SpscQueue, FullQueueDropsAndCountsWithoutOverwriting) {
  SpscQueue<int> q(4);
  for (int i = 0; i < 4; ++i) ASSERT_TRUE(q.push(i));
  EXPECT_FALSE(q.push(100));
  EXPECT_FALSE(q.push(101));
  EXPECT_EQ(q.dropped(), 2u);

  int out = -1;
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(q.pop(out));
    EXPECT_EQ(out, i) << "a dropped push overwrote a queued record";
  }
  EXPECT_FALSE(q.pop(out));
}

TEST(SpscQueue, AcceptsAgainOnceTheConsumerMakesRoom) {
  SpscQueue<int> q(2);
  ASSERT_TRUE(q.push(1));
  ASSERT_TRUE(q.push(2));
  ASSERT_FALSE(q.push(3));
  int out = 0;
  ASSERT_TRUE(q.pop(out));
  EXPECT_TRUE(q.push(4));
  ASSERT_TRUE(q.pop(out));
  EXPECT_EQ(out, 2);
  ASSERT_TRUE(q.pop(out));
  EXPECT_EQ(out, 4);
  EXPECT_EQ(q.dropped(), 1u);
}

TEST(SpscQueue, WrapsAroundOverManyCycles) {
  // 5 in, 5 out on 8 slots: the indices cross the end of the ring at a
  // different offset every cycle.
  SpscQueue<Sample> q(8);
  uint64_t next_in = 0, next_out = 0;
  for (int cycle = 0; cycle < 20000; ++cycle) {
    for (int i = 0; i < 5; ++i) ASSERT_TRUE(q.push(sample(next_in++)));
    Sample s;
    for (int i = 0; i < 5; ++i) {
      ASSERT_TRUE(q.pop(s));
      ASSERT_EQ(s.seq, next_out) << "cycle " << cycle;
      ASSERT_EQ(s.check, check_of(s.seq));
      ++next_out;
    }
    ASSERT_FALSE(q.pop(s));
  }
  EXPECT_EQ(q.dropped(), 0u);
}

// The loop's pattern: the producer never waits; each record is pushed once
// and either delivered or counted as dropped.
TEST(SpscQueue, TwoThreadsLoseNothingThatIsNotCountedAsDropped) {
  constexpr uint64_t kRecords = 1'000'000;
  SpscQueue<Sample> q(256);
  std::atomic<bool> producer_done{false};
  uint64_t refused = 0;

  std::thread producer([&] {
    for (uint64_t seq = 0; seq < kRecords; ++seq) {
      if (!q.push(sample(seq))) ++refused;
    }
    producer_done.store(true, std::memory_order_release);
  });

  uint64_t delivered = 0, out_of_order = 0, torn = 0;
  uint64_t last_seq = 0;
  Sample s;
  for (;;) {
    // Read before popping: once it is set, an empty pop means nothing is left.
    const bool done = producer_done.load(std::memory_order_acquire);
    if (!q.pop(s)) {
      if (done) break;
      continue;
    }
    if (s.check != check_of(s.seq)) ++torn;
    if (delivered > 0 && s.seq <= last_seq) ++out_of_order;
    last_seq = s.seq;
    ++delivered;
  }
  producer.join();

  EXPECT_EQ(torn, 0u);
  EXPECT_EQ(out_of_order, 0u);
  EXPECT_EQ(q.dropped(), refused);
  EXPECT_EQ(delivered + q.dropped(), kRecords);
  EXPECT_GT(delivered, 0u);
}

// With a producer that retries, nothing may be lost at all: every sequence
// number arrives exactly once and in order.
TEST(SpscQueue, TwoThreadsDeliverAMillionRecordsInOrder) {
  constexpr uint64_t kRecords = 1'000'000;
  SpscQueue<Sample> q(1024);  // ~1000 laps of the ring
  std::thread producer([&] {
    for (uint64_t seq = 0; seq < kRecords; ++seq) {
      while (!q.push(sample(seq))) std::this_thread::yield();
    }
  });

  uint64_t expected = 0, mismatches = 0;
  Sample s;
  while (expected < kRecords) {
    if (!q.pop(s)) {
      std::this_thread::yield();
      continue;
    }
    if (s.seq != expected || s.check != check_of(s.seq)) ++mismatches;
    expected = s.seq + 1;
  }
  producer.join();

  EXPECT_EQ(mismatches, 0u);
  EXPECT_FALSE(q.pop(s)) << "more records than were pushed";
}

}  // namespace
}  // namespace armloop::app
