// The hot primitives of every compiled-in path (portable, AVX2, AVX-512
// VNNI) against int64 / double references over odd shapes (vector tails,
// short tiles) and misaligned weight pointers (the line-aligned tiles), and
// the dense layers of the public API.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "nn_test_support.hpp"

#if defined(__linux__)
#include <sys/mman.h>
#include <unistd.h>
#endif

namespace {

const int kRows[] = {1, 2, 7, 13, 15, 16, 17, 31, 32, 33, 50, 64, 100, 129, 150, 257, 600, 800};
const int kCols[] = {1, 2, 3, 5, 6, 7, 8, 9, 13, 15, 16, 17, 31, 32, 33, 50, 63, 64, 65, 100, 127, 128, 129, 200, 255, 300};

TEST(Matvec, KernelPathIsOneOfTheCompiledVariants) {
  const std::string path = armloop_nn_kernel_path();
  bool found = false;
  for (const armloop_nn_kernels* k : nntest::variants()) found = found || path == k->name;
  EXPECT_TRUE(found) << path;
  EXPECT_STREQ(nntest::variants().front()->name, "portable");
  // the library picks the best path it has (the last in the list)
  EXPECT_EQ(path, nntest::variants().back()->name);
  RecordProperty("kernel_path", path);
}

TEST(Matvec, S8IsExactOnEveryPathShapeAndAlignment) {
  nntest::Rng rng(7);
  for (const armloop_nn_kernels* k : nntest::variants()) {
    for (int rows : kRows) {
      for (int cols : kCols) {
        const size_t n = static_cast<size_t>(rows) * static_cast<size_t>(cols);
        // the full int8 range, extremes over-represented
        std::vector<int8_t> store(n + 64);
        for (auto& e : store) {
          const int pick = rng.uniform_int(0, 9);
          e = static_cast<int8_t>(pick == 0 ? -128 : pick == 1 ? 127 : pick == 2 ? -127 : rng.uniform_int(-128, 127));
        }
        std::vector<int8_t> x = rng.s8(static_cast<size_t>(cols), -128, 127);
        std::vector<int32_t> add = rng.s32(static_cast<size_t>(rows), -1000000, 1000000);
        const size_t offset = static_cast<size_t>(rng.uniform_int(0, 63));
        const int8_t* w = store.data() + offset;
        const std::vector<int64_t> ref = nntest::ref_matvec(w, nullptr, rows, cols, x.data());
        std::vector<int32_t> y(static_cast<size_t>(rows), 0x5a5a5a5a);
        k->mv_s8(w, rows, cols, x.data(), nullptr, y.data());
        for (int r = 0; r < rows; ++r)
          ASSERT_EQ(y[static_cast<size_t>(r)], ref[static_cast<size_t>(r)])
              << k->name << " " << rows << "x" << cols << " offset " << offset << " row " << r;
        // with an addend, in place (add aliases y)
        std::vector<int32_t> inplace = add;
        k->mv_s8(w, rows, cols, x.data(), inplace.data(), inplace.data());
        for (int r = 0; r < rows; ++r)
          ASSERT_EQ(inplace[static_cast<size_t>(r)], ref[static_cast<size_t>(r)] + add[static_cast<size_t>(r)])
              << k->name << " " << rows << "x" << cols << " row " << r;
      }
    }
  }
}

TEST(Matvec, S8ExtremesDoNotOverflowTheTrick) {
  // all -128 weights against all -128 inputs, and +127 against -128
  for (const armloop_nn_kernels* k : nntest::variants()) {
    for (int cols : {1, 6, 8, 64, 200, 1000}) {
      const int rows = 33;
      for (int wv : {-128, 127, -127}) {
        std::vector<int8_t> w(static_cast<size_t>(rows) * static_cast<size_t>(cols), static_cast<int8_t>(wv));
        std::vector<int8_t> x(static_cast<size_t>(cols), static_cast<int8_t>(-128));
        std::vector<int32_t> y(static_cast<size_t>(rows));
        k->mv_s8(w.data(), rows, cols, x.data(), nullptr, y.data());
        for (int r = 0; r < rows; ++r) ASSERT_EQ(y[static_cast<size_t>(r)], int64_t{wv} * -128 * cols) << k->name;
      }
    }
  }
}

TEST(Matvec, F32MatchesDoubleOnEveryPathShapeAndAlignment) {
  nntest::Rng rng(8);
  for (const armloop_nn_kernels* k : nntest::variants()) {
    for (int rows : kRows) {
      for (int cols : kCols) {
        const size_t n = static_cast<size_t>(rows) * static_cast<size_t>(cols);
        std::vector<float> store = rng.f32(n + 16, 1.0f);
        std::vector<float> x = rng.f32(static_cast<size_t>(cols), 2.0f);
        std::vector<float> add = rng.f32(static_cast<size_t>(rows), 3.0f);
        const size_t offset = static_cast<size_t>(rng.uniform_int(0, 15));
        const float* w = store.data() + offset;
        const std::vector<double> ref = nntest::ref_matvec_f(w, nullptr, rows, cols, x.data());
        std::vector<float> y(static_cast<size_t>(rows));
        k->mv_f32(w, rows, cols, x.data(), nullptr, y.data());
        std::vector<float> inplace = add;
        k->mv_f32(w, rows, cols, x.data(), inplace.data(), inplace.data());
        for (int r = 0; r < rows; ++r) {
          double mag = 0.0;
          for (int c = 0; c < cols; ++c)
            mag += std::abs(double{w[static_cast<size_t>(r) * static_cast<size_t>(cols) + static_cast<size_t>(c)]} *
                            x[static_cast<size_t>(c)]);
          const double tol = 1e-6 * (mag + 1.0) * std::sqrt(static_cast<double>(cols) + 1.0);
          const size_t i = static_cast<size_t>(r);
          ASSERT_NEAR(y[i], ref[i], tol) << k->name << " " << rows << "x" << cols << " row " << r;
          ASSERT_NEAR(inplace[i], ref[i] + add[i], tol + 1e-6 * std::abs(add[i])) << k->name;
        }
      }
    }
  }
}

TEST(Matvec, ReadsNothingOutsideTheMatrix) {
  // weights placed at every offset inside a line, flush against the end of
  // NaN / garbage guard bytes on both sides: a vector path that let a byte
  // outside the matrix (or outside x) into a sum would poison the result
  for (const armloop_nn_kernels* k : nntest::variants()) {
    for (int cols : {1, 5, 6, 8, 9, 13, 16, 17, 32, 63, 64, 65, 128, 200}) {
      for (int rows : {1, 19, 32, 40, 130}) {
        for (size_t offset = 0; offset < 64; offset += (cols % 4 == 0 ? 1 : 5)) {
          const size_t n = static_cast<size_t>(rows) * static_cast<size_t>(cols);
          const size_t guard = 128;
          std::vector<float> wf(guard + n + guard, std::nanf(""));
          std::vector<int8_t> wq(guard + n + guard, static_cast<int8_t>(99));
          std::vector<float> xf(guard + static_cast<size_t>(cols) + guard, std::nanf(""));
          std::vector<int8_t> xq(guard + static_cast<size_t>(cols) + guard, static_cast<int8_t>(77));
          const size_t of = offset % 16, oq = offset;
          float* wfp = wf.data() + guard + of;
          int8_t* wqp = wq.data() + guard + oq;
          for (size_t i = 0; i < n; ++i) {
            wfp[i] = 0.25f;
            wqp[i] = 3;
          }
          for (size_t i = n; i < n + 64 && guard + of + i < wf.size(); ++i) wfp[i] = std::nanf("");
          float* xfp = xf.data() + guard;
          int8_t* xqp = xq.data() + guard;
          for (int c = 0; c < cols; ++c) {
            xfp[c] = 2.0f;
            xqp[c] = -5;
          }
          std::vector<float> yf(static_cast<size_t>(rows));
          std::vector<int32_t> yq(static_cast<size_t>(rows));
          k->mv_f32(wfp, rows, cols, xfp, nullptr, yf.data());
          k->mv_s8(wqp, rows, cols, xqp, nullptr, yq.data());
          for (int r = 0; r < rows; ++r) {
            ASSERT_FLOAT_EQ(yf[static_cast<size_t>(r)], 0.5f * static_cast<float>(cols))
                << k->name << " " << rows << "x" << cols << " offset " << of;
            ASSERT_EQ(yq[static_cast<size_t>(r)], -15 * cols) << k->name << " " << rows << "x" << cols << " offset " << oq;
          }
        }
      }
    }
  }
}

#if defined(__linux__)
// The same, enforced by the MMU: the matrix (and x) placed flush against an
// inaccessible page, before or after it. Any read outside faults.
class GuardedPages {
 public:
  GuardedPages() {
    page_ = static_cast<size_t>(sysconf(_SC_PAGESIZE));
    base_ = static_cast<unsigned char*>(
        mmap(nullptr, (kPages + 2) * page_, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0));
    if (base_ == MAP_FAILED) throw std::runtime_error("mmap");
    mprotect(base_, page_, PROT_NONE);
    mprotect(base_ + (kPages + 1) * page_, page_, PROT_NONE);
  }
  ~GuardedPages() { munmap(base_, (kPages + 2) * page_); }
  // `bytes` ending exactly at the upper guard page, or starting exactly after the lower one
  unsigned char* flush_end(size_t bytes) const { return base_ + (kPages + 1) * page_ - bytes; }
  unsigned char* flush_start() const { return base_ + page_; }
  size_t room() const { return kPages * page_; }

 private:
  static constexpr size_t kPages = 64;
  size_t page_ = 0;
  unsigned char* base_ = nullptr;
};

TEST(Matvec, NeverTouchesMemoryOutsideItsOperands) {
  GuardedPages wpages, xpages;
  for (const armloop_nn_kernels* k : nntest::variants()) {
    for (int cols : {1, 5, 6, 8, 9, 13, 15, 16, 17, 32, 63, 64, 65, 100, 128, 129, 200}) {
      for (int rows : {1, 3, 16, 17, 32, 33, 130, 256, 300}) {
        const size_t n = static_cast<size_t>(rows) * static_cast<size_t>(cols);
        if (n * sizeof(float) > wpages.room()) continue;
        for (int end_flush = 0; end_flush < 2; ++end_flush) {
          auto* wf = reinterpret_cast<float*>(end_flush ? wpages.flush_end(n * sizeof(float)) : wpages.flush_start());
          auto* xf = reinterpret_cast<float*>(end_flush ? xpages.flush_end(static_cast<size_t>(cols) * sizeof(float))
                                                        : xpages.flush_start());
          for (size_t i = 0; i < n; ++i) wf[i] = 0.5f;
          for (int c = 0; c < cols; ++c) xf[c] = 1.0f;
          std::vector<float> yf(static_cast<size_t>(rows));
          k->mv_f32(wf, rows, cols, xf, nullptr, yf.data());
          for (float v : yf) ASSERT_FLOAT_EQ(v, 0.5f * static_cast<float>(cols)) << k->name;
          auto* wq = reinterpret_cast<int8_t*>(end_flush ? wpages.flush_end(n) : wpages.flush_start());
          auto* xq = reinterpret_cast<int8_t*>(end_flush ? xpages.flush_end(static_cast<size_t>(cols)) : xpages.flush_start());
          for (size_t i = 0; i < n; ++i) wq[i] = -7;
          for (int c = 0; c < cols; ++c) xq[c] = 3;
          std::vector<int32_t> yq(static_cast<size_t>(rows));
          k->mv_s8(wq, rows, cols, xq, nullptr, yq.data());
          for (int32_t v : yq) ASSERT_EQ(v, -21 * cols) << k->name << " " << rows << "x" << cols;
        }
      }
    }
  }
}
#endif

TEST(Matvec, Requant2Sat16IsExactOnEveryPath) {
  nntest::Rng rng(9);
  const size_t n = 1000 + 7;
  std::vector<int32_t> a(n), am(n), as(n), b(n), bm(n), bs(n);
  for (int round = 0; round < 20; ++round) {
    for (size_t i = 0; i < n; ++i) {
      a[i] = rng.uniform_int(0, 3) == 0 ? rng.uniform_int(INT32_MIN, INT32_MAX) : rng.uniform_int(-5000000, 5000000);
      b[i] = rng.uniform_int(0, 3) == 0 ? rng.uniform_int(INT32_MIN, INT32_MAX) : rng.uniform_int(-5000000, 5000000);
      am[i] = rng.uniform_int(0, 7) == 0 ? 0 : rng.uniform_int(INT32_C(1) << 30, INT32_MAX);
      bm[i] = rng.uniform_int(0, 7) == 0 ? 0 : rng.uniform_int(INT32_C(1) << 30, INT32_MAX);
      as[i] = rng.uniform_int(-31, 30);
      bs[i] = rng.uniform_int(0, 1) == 0 ? rng.uniform_int(-31, 30) : rng.uniform_int(-14, -4);
    }
    for (const armloop_nn_kernels* k : nntest::variants()) {
      std::vector<int16_t> out(n);
      k->requant2_sat16(a.data(), am.data(), as.data(), b.data(), bm.data(), bs.data(), out.data(),
                        static_cast<int32_t>(n));
      for (size_t i = 0; i < n; ++i) {
        const int64_t ref = nntest::ref_sat16(nntest::ref_requantize(a[i], am[i], as[i]) +
                                              nntest::ref_requantize(b[i], bm[i], bs[i]));
        ASSERT_EQ(out[i], ref) << k->name << " " << i << ": " << a[i] << " " << am[i] << " " << as[i] << " | " << b[i]
                               << " " << bm[i] << " " << bs[i];
      }
    }
  }
}

TEST(Matvec, GruNSat16IsExactOnEveryPath) {
  nntest::Rng rng(12);
  const size_t n = 600 + 9;
  std::vector<int32_t> a(n), am(n), as(n), b(n), bm(n), bs(n);
  std::vector<int16_t> r(n);
  for (int round = 0; round < 20; ++round) {
    for (size_t i = 0; i < n; ++i) {
      a[i] = rng.uniform_int(0, 3) == 0 ? rng.uniform_int(INT32_MIN, INT32_MAX) : rng.uniform_int(-5000000, 5000000);
      b[i] = rng.uniform_int(0, 3) == 0 ? rng.uniform_int(INT32_MIN, INT32_MAX) : rng.uniform_int(-5000000, 5000000);
      am[i] = rng.uniform_int(0, 7) == 0 ? 0 : rng.uniform_int(INT32_C(1) << 30, INT32_MAX);
      bm[i] = rng.uniform_int(0, 7) == 0 ? 0 : rng.uniform_int(INT32_C(1) << 30, INT32_MAX);
      as[i] = rng.uniform_int(0, 1) == 0 ? rng.uniform_int(-31, 30) : rng.uniform_int(-14, -4);
      bs[i] = rng.uniform_int(0, 1) == 0 ? rng.uniform_int(-31, 30) : rng.uniform_int(-14, -4);
      r[i] = static_cast<int16_t>(rng.uniform_int(0, 4) == 0 ? 32767 : rng.uniform_int(0, 32767));
    }
    for (const armloop_nn_kernels* k : nntest::variants()) {
      std::vector<int16_t> out(n);
      k->gru_n_sat16(a.data(), am.data(), as.data(), b.data(), bm.data(), bs.data(), r.data(), out.data(),
                     static_cast<int32_t>(n));
      for (size_t i = 0; i < n; ++i) {
        const int64_t gx = nntest::ref_requantize(a[i], am[i], as[i]);
        const int64_t gh = nntest::ref_sat16(nntest::ref_requantize(b[i], bm[i], bs[i]));
        const int64_t ref = nntest::ref_sat16(gx + nntest::ref_rshift_round(r[i] * gh, 15));
        ASSERT_EQ(out[i], ref) << k->name << " " << i;
      }
    }
  }
}

// ---- public dense layers ----------------------------------------------------

TEST(Dense, S8AndS8S32MatchTheReference) {
  nntest::Rng rng(10);
  const int shapes[][2] = {{7, 13}, {1, 1}, {200, 50}, {50, 2}, {6, 800}, {65, 17}, {300, 31}};
  for (const auto& s : shapes) {
    const int in = s[0], out = s[1];
    const double s_in = 1.0 / 128.0, s_out = 0.05;
    nntest::QuantRows q = nntest::make_quant_rows(rng, out, in, s_in, s_out, 0.3, 0.5, true);
    armloop_nn_dense_s8_params p{in, out, q.w.data(), q.bias.data(), q.mult.data(), q.shift.data()};
    for (int trial = 0; trial < 10; ++trial) {
      std::vector<int8_t> x = rng.s8(static_cast<size_t>(in), -128, 127);
      const std::vector<int64_t> acc = nntest::ref_matvec(q.w.data(), q.bias.data(), out, in, x.data());
      std::vector<int32_t> y32(static_cast<size_t>(out));
      std::vector<int8_t> y8(static_cast<size_t>(out));
      armloop_nn_dense_s8_s32(&p, x.data(), y32.data());
      armloop_nn_dense_s8(&p, x.data(), y8.data());
      for (size_t c = 0; c < static_cast<size_t>(out); ++c) {
        ASSERT_EQ(y32[c], acc[c]) << in << "x" << out;
        ASSERT_EQ(y8[c], nntest::ref_sat8(nntest::ref_requantize(acc[c], q.mult[c], q.shift[c]))) << in << "x" << out;
      }
      // every path, through the table entry points
      for (const armloop_nn_kernels* k : nntest::variants()) {
        std::vector<int8_t> yk(static_cast<size_t>(out));
        armloop_nn_dense_s8_with(k, &p, x.data(), yk.data());
        ASSERT_EQ(yk, y8) << k->name;
      }
    }
  }
}

TEST(Dense, F32MatchesDouble) {
  nntest::Rng rng(11);
  const int shapes[][2] = {{7, 13}, {1, 1}, {200, 50}, {50, 2}, {6, 800}};
  for (const auto& s : shapes) {
    const int in = s[0], out = s[1];
    std::vector<float> w = rng.f32(static_cast<size_t>(in) * static_cast<size_t>(out), 0.5f);
    std::vector<float> b = rng.f32(static_cast<size_t>(out), 0.5f);
    std::vector<float> x = rng.f32(static_cast<size_t>(in), 1.0f);
    armloop_nn_dense_f32_params p{in, out, w.data(), b.data()};
    std::vector<float> y(static_cast<size_t>(out));
    armloop_nn_dense_f32(&p, x.data(), y.data());
    const std::vector<double> ref = nntest::ref_matvec_f(w.data(), b.data(), out, in, x.data());
    for (size_t c = 0; c < static_cast<size_t>(out); ++c) EXPECT_NEAR(y[c], ref[c], 2e-5) << in << "x" << out;
  }
}

}  // namespace
