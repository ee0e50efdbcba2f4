#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "armloop/core/splitmix64.hpp"
#include "armloop/core/trajectory.hpp"

namespace armloop {
namespace {

const Vec2 kAnchor(0.2, -0.5);

Reference<2> sample(const Trajectory<2>& trajectory, double t) {
  Reference<2> r;
  trajectory.sample(t, r);
  return r;
}

SinesTrajectory<2> sines(uint64_t seed) {
  SinesSpec spec;
  spec.seed = seed;
  return SinesTrajectory<2>(spec, kAnchor);
}

TEST(SplitMix64, MatchesTheReferenceSequence) {
  SplitMix64 rng(0);  // Vigna's splitmix64.c from state 0
  EXPECT_EQ(rng.next(), 0xE220A8397B1DCDAFull);
  EXPECT_EQ(rng.next(), 0x6E789E6AA1B965F4ull);
  EXPECT_EQ(rng.next(), 0x06C45D188009454Full);
}

TEST(SinesTrajectory, StartsAtRestAtTheAnchor) {
  const auto trajectory = sines(1);
  const Reference<2> r0 = sample(trajectory, 0.0);
  EXPECT_EQ(r0.q, kAnchor);
  EXPECT_TRUE(r0.dq.isZero(0.0));
  EXPECT_TRUE(r0.ddq.isZero(0.0));
  const Reference<2> before = sample(trajectory, -1.0);
  EXPECT_EQ(before.q, kAnchor);
  // Continuous into t > 0: q - anchor = O(t^4), qd = O(t^3), qdd = O(t^2).
  const Reference<2> r1 = sample(trajectory, 1e-3);
  EXPECT_LT((r1.q - kAnchor).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_LT(r1.dq.cwiseAbs().maxCoeff(), 1e-7);
  EXPECT_LT(r1.ddq.cwiseAbs().maxCoeff(), 1e-3);
}

TEST(SinesTrajectory, IsTwiceContinuouslyDifferentiableAcrossTheFadeIn) {
  const auto trajectory = sines(3);
  const double ramp = SinesSpec{}.ramp_s, eps = 1e-9;
  const Reference<2> a = sample(trajectory, ramp - eps), b = sample(trajectory, ramp + eps);
  EXPECT_LT((a.q - b.q).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_LT((a.dq - b.dq).cwiseAbs().maxCoeff(), 1e-7);
  EXPECT_LT((a.ddq - b.ddq).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(SinesTrajectory, DerivativesMatchFiniteDifferences) {
  for (uint64_t seed : {1u, 2u, 3u, 77u}) {
    const auto trajectory = sines(seed);
    const double h = 1e-5;
    for (double t = h; t < 12.0; t += 0.0173) {  // through the fade-in and beyond
      const Reference<2> r = sample(trajectory, t);
      const Reference<2> plus = sample(trajectory, t + h), minus = sample(trajectory, t - h);
      EXPECT_LT(((plus.q - minus.q) / (2 * h) - r.dq).cwiseAbs().maxCoeff(), 1e-7)
          << "seed " << seed << " t " << t;
      EXPECT_LT(((plus.dq - minus.dq) / (2 * h) - r.ddq).cwiseAbs().maxCoeff(), 1e-6)
          << "seed " << seed << " t " << t;
    }
  }
}

// Golden values: a seed names one trajectory forever. Changing the draw
// order or the scaling is a change of the family and must change these.
// They were cross-checked against an independent Python transcription of
// the definition in trajectory.hpp (same digits).
TEST(SinesTrajectory, SeedsAreDeterministic) {
  const Reference<2> s1 = sample(sines(1), 2.5), s2 = sample(sines(2), 7.0);
  EXPECT_NEAR(s1.q(0), 0.30093007607495392, 1e-12);
  EXPECT_NEAR(s1.q(1), -0.014111266380607279, 1e-12);
  EXPECT_NEAR(s1.dq(1), -0.28202163755515319, 1e-12);
  EXPECT_NEAR(s2.q(0), 0.60367659890445613, 1e-12);
  EXPECT_NEAR(s2.q(1), -0.90564245775738672, 1e-12);
  EXPECT_NEAR(s2.ddq(0), -1.3346375682777796, 1e-12);
  // Same seed, same numbers; another seed, other numbers.
  EXPECT_EQ(sample(sines(5), 3.3).q, sample(sines(5), 3.3).q);
  EXPECT_NE(sample(sines(5), 3.3).q, sample(sines(6), 3.3).q);
}

TEST(SinesTrajectory, StaysWithinTheAmplitudeBoundAndUsesMostOfIt) {
  const SinesSpec defaults;
  for (uint64_t seed = 0; seed < 100; ++seed) {
    const auto trajectory = sines(seed);
    Vec2 peak = Vec2::Zero();
    for (double t = 0.0; t < 60.0; t += 0.01) {
      peak = peak.cwiseMax((sample(trajectory, t).q - kAnchor).cwiseAbs());
    }
    for (int j = 0; j < 2; ++j) {
      EXPECT_LE(peak(j), defaults.amplitude_rad[j]) << "seed " << seed << " joint " << j;
      EXPECT_GE(peak(j), 0.4 * defaults.amplitude_rad[j]) << "seed " << seed << " joint " << j;
    }
  }
}

TEST(SinesTrajectory, NameAndDuration) {
  const auto trajectory = sines(42);
  EXPECT_EQ(trajectory.name(), "sines:42");
  EXPECT_TRUE(std::isinf(trajectory.duration()));
}

TEST(SinesTrajectory, RejectsUnusableSpecs) {
  const auto expect_invalid = [](SinesSpec spec, const char* what) {
    try {
      SinesTrajectory<2> t(spec, kAnchor);
      ADD_FAILURE() << "accepted a spec with " << what;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  SinesSpec spec;
  spec.terms = 0;
  expect_invalid(spec, "terms");
  spec = SinesSpec{};
  spec.min_freq_hz = 0.6;  // above max
  expect_invalid(spec, "frequencies");
  spec = SinesSpec{};
  spec.amplitude_rad[1] = -0.1;
  expect_invalid(spec, "amplitude_rad[1]");
  spec = SinesSpec{};
  spec.ramp_s = 0.0;
  expect_invalid(spec, "ramp_s");
  EXPECT_THROW(SinesTrajectory<2>(SinesSpec{}, Vec2(NAN, 0.0)), std::invalid_argument);
}

TEST(MakeTrajectory, ParsesSinesSpecs) {
  const auto trajectory = make_trajectory<2>("sines:18446744073709551615", kAnchor);
  EXPECT_EQ(trajectory->name(), "sines:18446744073709551615");
  EXPECT_EQ(sample(*make_trajectory<2>("sines:7", kAnchor), 4.0).q, sample(sines(7), 4.0).q);
  for (const char* bad : {"sines:", "sines:abc", "sines:-1", "sines:+1", "sines:1x", "sines: 1",
                          "sines:18446744073709551616"}) {
    try {
      make_trajectory<2>(bad, kAnchor);
      ADD_FAILURE() << "accepted " << bad;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("SEED must be a decimal integer"), std::string::npos)
          << e.what();
    }
  }
  try {
    make_trajectory<2>("circle:3", kAnchor);
    ADD_FAILURE() << "accepted circle:3";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("expected 'sines:SEED' or the path of a .csv file"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace armloop
