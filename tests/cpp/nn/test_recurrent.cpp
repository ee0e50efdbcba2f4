// LSTM and GRU steps: float32 against the PyTorch equations in float,
// int8 against the int64 reference of docs/nn_runtime.md (bit for bit), on
// every compiled-in path, over many streamed steps; determinism; scratch
// contents never matter; portable and vector paths give identical integers.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "nn_test_models.hpp"

namespace {

using nntest::AlignedBuffer;
using nntest::Rng;

struct Shape {
  int in, hid;
};
const Shape kShapes[] = {{7, 13}, {6, 200}, {3, 1}, {5, 33}, {1, 64}, {9, 17}};

std::vector<float> random_inputs(Rng& rng, int n) { return rng.f32(static_cast<size_t>(n), 2.5f); }

TEST(Lstm, F32StepMatchesTheTorchEquations) {
  Rng rng(21);
  for (const Shape s : kShapes) {
    nntest::LstmF32 L(rng, s.in, s.hid);
    for (const armloop_nn_kernels* k : nntest::variants()) {
      AlignedBuffer scratch(armloop_nn_lstm_step_f32_buffer_size(&L.p));
      std::vector<float> h(static_cast<size_t>(s.hid)), c(h.size()), hr(h.size()), cr(h.size());
      Rng xs(99);
      for (int t = 0; t < 40; ++t) {
        const std::vector<float> x = random_inputs(xs, s.in);
        armloop_nn_lstm_step_f32_with(k, &L.p, x.data(), h.data(), c.data(), scratch.get());
        L.ref_step(x.data(), hr, cr);
        for (size_t j = 0; j < h.size(); ++j) {
          ASSERT_NEAR(h[j], hr[j], 2e-5) << k->name << " " << s.in << "x" << s.hid << " t " << t << " j " << j;
          ASSERT_NEAR(c[j], cr[j], 2e-5 * (1.0 + std::abs(cr[j]))) << k->name << " t " << t;
        }
      }
    }
  }
}

TEST(Gru, F32StepMatchesTheTorchEquations) {
  Rng rng(22);
  for (const Shape s : kShapes) {
    nntest::GruF32 G(rng, s.in, s.hid);
    for (const armloop_nn_kernels* k : nntest::variants()) {
      AlignedBuffer scratch(armloop_nn_gru_step_f32_buffer_size(&G.p));
      std::vector<float> h(static_cast<size_t>(s.hid)), hr(h.size());
      Rng xs(98);
      for (int t = 0; t < 40; ++t) {
        const std::vector<float> x = random_inputs(xs, s.in);
        armloop_nn_gru_step_f32_with(k, &G.p, x.data(), h.data(), scratch.get());
        G.ref_step(x.data(), hr);
        for (size_t j = 0; j < h.size(); ++j)
          ASSERT_NEAR(h[j], hr[j], 2e-5) << k->name << " " << s.in << "x" << s.hid << " t " << t << " j " << j;
      }
    }
  }
}

TEST(Lstm, PublicF32StepUsesTheLibrarysPath) {
  Rng rng(23);
  nntest::LstmF32 L(rng, 6, 200);
  AlignedBuffer s1(armloop_nn_lstm_step_f32_buffer_size(&L.p)), s2(armloop_nn_lstm_step_f32_buffer_size(&L.p));
  std::vector<float> h1(200), c1(200), h2(200), c2(200);
  const armloop_nn_kernels* best = nntest::variants().back();
  for (int t = 0; t < 10; ++t) {
    const std::vector<float> x = random_inputs(rng, 6);
    armloop_nn_lstm_step_f32(&L.p, x.data(), h1.data(), c1.data(), s1.get());
    armloop_nn_lstm_step_f32_with(best, &L.p, x.data(), h2.data(), c2.data(), s2.get());
  }
  EXPECT_EQ(0, std::memcmp(h1.data(), h2.data(), h1.size() * sizeof(float)));
  EXPECT_EQ(0, std::memcmp(c1.data(), c2.data(), c1.size() * sizeof(float)));
}

TEST(Lstm, S8StepMatchesTheIntegerReferenceBitForBit) {
  Rng rng(31);
  for (const Shape s : kShapes) {
    nntest::LstmS8 L(rng, s.in, s.hid, 3.0 / 127.0);
    for (const armloop_nn_kernels* k : nntest::variants()) {
      AlignedBuffer scratch(armloop_nn_lstm_step_s8_buffer_size(&L.p));
      std::vector<int8_t> h(static_cast<size_t>(s.hid)), hr(h.size());
      std::vector<int16_t> c(h.size()), cr(h.size());
      Rng xs(97);
      int saturated_gates = 0;
      for (int t = 0; t < 60; ++t) {
        const std::vector<int8_t> x = xs.s8(static_cast<size_t>(s.in), -128, 127);
        armloop_nn_lstm_step_s8_with(k, &L.p, x.data(), h.data(), c.data(), scratch.get());
        L.ref_step(x.data(), hr, cr);
        ASSERT_EQ(h, hr) << k->name << " " << s.in << "x" << s.hid << " t " << t;
        ASSERT_EQ(c, cr) << k->name << " " << s.in << "x" << s.hid << " t " << t;
        for (int16_t v : c) saturated_gates += (v == 32767 || v == -32768);
      }
      // the data exercise the interesting ranges (not all zero, not all saturated)
      bool nonzero = false;
      for (int8_t v : h) nonzero = nonzero || v != 0;
      EXPECT_TRUE(nonzero) << s.in << "x" << s.hid;
      EXPECT_LT(saturated_gates, 60 * s.hid / 2);
    }
  }
}

TEST(Gru, S8StepMatchesTheIntegerReferenceBitForBit) {
  Rng rng(32);
  for (const Shape s : kShapes) {
    nntest::GruS8 G(rng, s.in, s.hid, 3.0 / 127.0);
    for (const armloop_nn_kernels* k : nntest::variants()) {
      AlignedBuffer scratch(armloop_nn_gru_step_s8_buffer_size(&G.p));
      std::vector<int16_t> h(static_cast<size_t>(s.hid)), hr(h.size());
      Rng xs(96);
      for (int t = 0; t < 60; ++t) {
        const std::vector<int8_t> x = xs.s8(static_cast<size_t>(s.in), -128, 127);
        armloop_nn_gru_step_s8_with(k, &G.p, x.data(), h.data(), scratch.get());
        G.ref_step(x.data(), hr);
        ASSERT_EQ(h, hr) << k->name << " " << s.in << "x" << s.hid << " t " << t;
      }
      bool nonzero = false;
      for (int16_t v : h) nonzero = nonzero || v != 0;
      EXPECT_TRUE(nonzero);
    }
  }
}

TEST(Recurrent, S8SaturatedRequantisationEdges) {
  // huge multipliers push every gate into saturation; the GRU's unsaturated
  // gx (wider than int16, even than int32 before the sum) must still agree
  Rng rng(33);
  nntest::GruS8 G(rng, 6, 40, 3.0 / 127.0);
  nntest::LstmS8 L(rng, 6, 40, 3.0 / 127.0);
  for (auto* q : {&G.ih, &G.hh, &L.ih, &L.hh})
    for (size_t r = 0; r < q->mult.size(); ++r) {
      q->mult[r] = INT32_MAX;
      q->shift[r] = r % 3 == 0 ? 30 : (r % 3 == 1 ? 20 : -31);
    }
  for (const armloop_nn_kernels* k : nntest::variants()) {
    AlignedBuffer sg(armloop_nn_gru_step_s8_buffer_size(&G.p)), sl(armloop_nn_lstm_step_s8_buffer_size(&L.p));
    std::vector<int16_t> h(40), hr(40), c(40), cr(40);
    std::vector<int8_t> hq(40), hqr(40);
    Rng xs(5);
    for (int t = 0; t < 20; ++t) {
      const std::vector<int8_t> x = xs.s8(6, -128, 127);
      armloop_nn_gru_step_s8_with(k, &G.p, x.data(), h.data(), sg.get());
      G.ref_step(x.data(), hr);
      ASSERT_EQ(h, hr) << k->name << " t " << t;
      armloop_nn_lstm_step_s8_with(k, &L.p, x.data(), hq.data(), c.data(), sl.get());
      L.ref_step(x.data(), hqr, cr);
      ASSERT_EQ(hq, hqr) << k->name << " t " << t;
      ASSERT_EQ(c, cr) << k->name << " t " << t;
    }
  }
}

TEST(Recurrent, S8IsDeterministicAndScratchContentsNeverMatter) {
  Rng rng(34);
  nntest::LstmS8 L(rng, 6, 200, 3.0 / 127.0);
  nntest::GruS8 G(rng, 6, 200, 3.0 / 127.0);
  AlignedBuffer sl(armloop_nn_lstm_step_s8_buffer_size(&L.p)), sg(armloop_nn_gru_step_s8_buffer_size(&G.p));
  auto run = [&](unsigned char fill) {
    std::vector<int8_t> h(200);
    std::vector<int16_t> c(200), g(200);
    std::vector<int8_t> trace;
    Rng xs(3);
    for (int t = 0; t < 100; ++t) {
      const std::vector<int8_t> x = xs.s8(6, -128, 127);
      sl.fill(fill);
      sg.fill(static_cast<unsigned char>(fill ^ 0x5a));
      armloop_nn_lstm_step_s8(&L.p, x.data(), h.data(), c.data(), sl.get());
      armloop_nn_gru_step_s8(&G.p, x.data(), g.data(), sg.get());
      trace.insert(trace.end(), h.begin(), h.end());
      for (int16_t v : c) trace.push_back(static_cast<int8_t>(v));
      for (int16_t v : g) trace.push_back(static_cast<int8_t>(v >> 8));
    }
    return trace;
  };
  const std::vector<int8_t> a = run(0x00), b = run(0xff), c = run(0xa5);
  EXPECT_EQ(a, b);
  EXPECT_EQ(a, c);
}

TEST(Recurrent, PortableAndVectorPathsGiveIdenticalIntegers) {
  const std::vector<const armloop_nn_kernels*> ks = nntest::variants();
  if (ks.size() < 2) GTEST_SKIP() << "only the portable path is compiled into this build";
  Rng rng(35);
  nntest::LstmS8 L(rng, 6, 200, 3.0 / 127.0);
  nntest::GruS8 G(rng, 6, 200, 3.0 / 127.0);
  struct Run {
    std::vector<int8_t> h = std::vector<int8_t>(200);
    std::vector<int16_t> c = std::vector<int16_t>(200), g = std::vector<int16_t>(200);
  };
  std::vector<Run> runs(ks.size());
  AlignedBuffer sl(armloop_nn_lstm_step_s8_buffer_size(&L.p)), sg(armloop_nn_gru_step_s8_buffer_size(&G.p));
  Rng xs(4);
  for (int t = 0; t < 500; ++t) {
    const std::vector<int8_t> x = xs.s8(6, -128, 127);
    for (size_t v = 0; v < ks.size(); ++v) {
      armloop_nn_lstm_step_s8_with(ks[v], &L.p, x.data(), runs[v].h.data(), runs[v].c.data(), sl.get());
      armloop_nn_gru_step_s8_with(ks[v], &G.p, x.data(), runs[v].g.data(), sg.get());
    }
    for (size_t v = 1; v < ks.size(); ++v) {
      ASSERT_EQ(runs[v].h, runs[0].h) << ks[v]->name << " vs portable, t " << t;
      ASSERT_EQ(runs[v].c, runs[0].c) << ks[v]->name << " vs portable, t " << t;
      ASSERT_EQ(runs[v].g, runs[0].g) << ks[v]->name << " vs portable, t " << t;
    }
  }
}

TEST(Recurrent, BufferSizesKeepEveryPartAligned) {
  Rng rng(36);
  for (const Shape s : kShapes) {
    nntest::LstmS8 L(rng, s.in, s.hid, 0.02);
    nntest::GruS8 G(rng, s.in, s.hid, 0.02);
    nntest::LstmF32 Lf(rng, s.in, s.hid);
    nntest::GruF32 Gf(rng, s.in, s.hid);
    for (size_t b : {armloop_nn_lstm_step_s8_buffer_size(&L.p), armloop_nn_gru_step_s8_buffer_size(&G.p),
                     armloop_nn_lstm_step_f32_buffer_size(&Lf.p), armloop_nn_gru_step_f32_buffer_size(&Gf.p)}) {
      EXPECT_GT(b, 0u);
      EXPECT_EQ(b % ARMLOOP_NN_ALIGNMENT, 0u);
    }
  }
}

}  // namespace
