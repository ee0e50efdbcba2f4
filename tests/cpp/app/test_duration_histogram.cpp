// DurationHistogram: quantiles at 0.25 us resolution, the overflow bin, and
// no allocation in add().
#include <gtest/gtest.h>

#include <memory>

#include "armloop/app/duration_histogram.hpp"
#include "malloc_guard.hpp"

namespace armloop::app {
namespace {

TEST(DurationHistogram, EmptyReadsZero) {
  const DurationHistogram h;
  EXPECT_EQ(h.count(), 0);
  EXPECT_EQ(h.quantile_ns(0.5), 0.0);
}

TEST(DurationHistogram, QuantilesAreBinUpperEdgesCappedAtTheMax) {
  auto h = std::make_unique<DurationHistogram>();
  for (uint32_t k = 1; k <= 100; ++k) h->add(k * 1000);  // 1 .. 100 us
  EXPECT_EQ(h->count(), 100);
  EXPECT_EQ(h->max_ns(), 100000u);
  EXPECT_DOUBLE_EQ(h->quantile_ns(0.5), 50250.0) << "50 us lies in [50, 50.25) us";
  EXPECT_DOUBLE_EQ(h->quantile_ns(0.99), 99250.0);
  EXPECT_DOUBLE_EQ(h->quantile_ns(1.0), 100000.0) << "never beyond the largest sample";
}

TEST(DurationHistogram, BeyondTwoMillisecondsReportsTheMax) {
  auto h = std::make_unique<DurationHistogram>();
  h->add(10'000);
  h->add(5'000'000);
  h->add(7'000'000);
  EXPECT_DOUBLE_EQ(h->quantile_ns(0.99), 7'000'000.0);
  EXPECT_DOUBLE_EQ(h->quantile_ns(0.3), 10'250.0);
}

TEST(DurationHistogram, AddAllocatesNothing) {
  auto h = std::make_unique<DurationHistogram>();
  armloop::testing::MallocGuard guard;
  for (uint32_t k = 0; k < 100000; ++k) h->add(k * 37u);
  EXPECT_EQ(guard.allocations(), 0u);
}

}  // namespace
}  // namespace armloop::app
