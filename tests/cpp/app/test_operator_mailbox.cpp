// OperatorMailbox: each post_*() reaches its own OperatorRequest field,
// take() empties the mailbox, requests between two takes collapse, and no
// e-stop is lost to a take() running at the same time on another thread.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <thread>

#include "armloop/app/operator_mailbox.hpp"

namespace armloop::app {
namespace {

using Clock = std::chrono::steady_clock;

// True when `r` asks for nothing.
bool is_empty(const OperatorRequest& r) {
  return !r.estop && !r.start && !r.stop && !r.clear_faults && r.select_trajectory == -1 &&
         r.set_controller == -1;
}

TEST(OperatorMailbox, StartsEmpty) {
  OperatorMailbox mailbox;
  EXPECT_TRUE(is_empty(mailbox.take()));
}

TEST(OperatorMailbox, EachPostSetsOnlyItsOwnField) {
  OperatorMailbox mailbox;
  OperatorRequest r;

  mailbox.post_estop();
  r = mailbox.take();
  EXPECT_TRUE(r.estop);
  r.estop = false;
  EXPECT_TRUE(is_empty(r));

  mailbox.post_start();
  r = mailbox.take();
  EXPECT_TRUE(r.start);
  r.start = false;
  EXPECT_TRUE(is_empty(r));

  mailbox.post_stop();
  r = mailbox.take();
  EXPECT_TRUE(r.stop);
  r.stop = false;
  EXPECT_TRUE(is_empty(r));

  mailbox.post_clear_faults();
  r = mailbox.take();
  EXPECT_TRUE(r.clear_faults);
  r.clear_faults = false;
  EXPECT_TRUE(is_empty(r));

  mailbox.post_select_trajectory(7);
  r = mailbox.take();
  EXPECT_EQ(r.select_trajectory, 7);
  r.select_trajectory = -1;
  EXPECT_TRUE(is_empty(r));

  mailbox.post_set_controller(0);  // CONTROLLER_NONE is a real request, not "keep"
  r = mailbox.take();
  EXPECT_EQ(r.set_controller, 0);
  r.set_controller = -1;
  EXPECT_TRUE(is_empty(r));
}

TEST(OperatorMailbox, TakeClearsEverything) {
  OperatorMailbox mailbox;
  mailbox.post_estop();
  mailbox.post_start();
  mailbox.post_stop();
  mailbox.post_clear_faults();
  mailbox.post_select_trajectory(2);
  mailbox.post_set_controller(1);
  EXPECT_FALSE(is_empty(mailbox.take()));
  EXPECT_TRUE(is_empty(mailbox.take()));
}

TEST(OperatorMailbox, RequestsBetweenTwoTakesCollapse) {
  OperatorMailbox mailbox;
  mailbox.post_estop();
  mailbox.post_estop();
  mailbox.post_start();
  mailbox.post_select_trajectory(3);
  mailbox.post_select_trajectory(5);  // the latest selection wins
  mailbox.post_set_controller(1);
  mailbox.post_set_controller(0);

  const OperatorRequest r = mailbox.take();
  EXPECT_TRUE(r.estop);
  EXPECT_TRUE(r.start);
  EXPECT_FALSE(r.stop);
  EXPECT_FALSE(r.clear_faults);
  EXPECT_EQ(r.select_trajectory, 5);
  EXPECT_EQ(r.set_controller, 0);
  EXPECT_TRUE(is_empty(mailbox.take())) << "two presses are one e-stop, taken once";
}

// The LCM thread posts e-stops one at a time and waits until the loop has
// seen each; a second thread hammers the same flag word with post_start()
// and the loop take()s as fast as it can. A post lost between two takes
// (e.g. to a non-atomic read-modify-write) leaves the poster waiting.
TEST(OperatorMailbox, NoEstopIsLostToConcurrentTakes) {
  constexpr int kEstops = 20000;
  OperatorMailbox mailbox;
  std::atomic<int> posted{0};     // e-stops posted so far
  std::atomic<int> seen{0};       // highest e-stop the loop has seen
  std::atomic<bool> done{false};
  std::atomic<int> lost_at{-1};

  std::thread estop_poster([&] {
    for (int i = 1; i <= kEstops; ++i) {
      posted.store(i, std::memory_order_relaxed);
      mailbox.post_estop();  // release: `posted` is visible to the take() that sees this
      const auto deadline = Clock::now() + std::chrono::seconds(5);
      while (seen.load(std::memory_order_acquire) < i) {
        if (Clock::now() > deadline) {
          lost_at.store(i);
          done.store(true);
          return;
        }
        std::this_thread::yield();
      }
    }
    done.store(true);
  });
  std::thread start_poster([&] {
    while (!done.load(std::memory_order_relaxed)) {
      mailbox.post_start();
      std::this_thread::yield();  // two cores: let the e-stop poster run
    }
  });

  int64_t takes = 0, estops_taken = 0;
  while (!done.load(std::memory_order_relaxed)) {
    const OperatorRequest r = mailbox.take();
    ++takes;
    if (r.estop) {
      ++estops_taken;
      seen.store(posted.load(std::memory_order_relaxed), std::memory_order_release);
    }
    // Mostly spinning, so posts land inside take() too; now and then let
    // the posters run when the cores are shared.
    if (takes % 256 == 0) std::this_thread::yield();
  }
  estop_poster.join();
  start_poster.join();

  EXPECT_EQ(lost_at.load(), -1) << "e-stop " << lost_at.load() << " never reached a take() ("
                                << takes << " takes)";
  EXPECT_EQ(estops_taken, kEstops) << "each e-stop was posted only after the previous one was seen";
}

// Without waiting for each other, a burst of posts still ends in a take()
// that sees the last one: nothing stays stuck in the mailbox.
TEST(OperatorMailbox, LastRequestOfABurstIsAlwaysTaken) {
  constexpr int kPosts = 200000;
  OperatorMailbox mailbox;
  std::atomic<bool> done{false};
  std::thread poster([&] {
    for (int i = 0; i < kPosts; ++i) mailbox.post_select_trajectory(i % 64);
    mailbox.post_estop();
    done.store(true, std::memory_order_release);
  });

  bool estop_seen = false;
  int32_t last_selection = -1;
  for (;;) {
    const bool finished = done.load(std::memory_order_acquire);
    const OperatorRequest r = mailbox.take();
    estop_seen = estop_seen || r.estop;
    if (r.select_trajectory != -1) last_selection = r.select_trajectory;
    if (finished) break;  // this take() came after the final posts
  }
  poster.join();

  EXPECT_TRUE(estop_seen);
  EXPECT_EQ(last_selection, (kPosts - 1) % 64);
  EXPECT_TRUE(is_empty(mailbox.take()));
}

}  // namespace
}  // namespace armloop::app
