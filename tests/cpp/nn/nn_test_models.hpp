// Random recurrent layers and whole networks for the armloop::nn suites, in
// both precisions, quantised the exporter's way (docs/nn_runtime.md), with
// straightforward references: the PyTorch equations in float / double and
// the int8 arithmetic of the page in int64.
#pragma once

#include <cmath>
#include <cstdint>
#include <memory>
#include <vector>

#include "nn_test_support.hpp"

namespace nntest {

constexpr double kSh = 1.0 / 128.0;  // s_h
constexpr double kQ11 = 1.0 / 2048.0;

inline float sigmoidf_ref(float v) { return 1.0f / (1.0f + std::exp(-v)); }

// ---- float32 layers ------------------------------------------------------------

struct LstmF32 {
  int I, H;
  std::vector<float> wih, whh, bias;
  armloop_nn_lstm_f32_params p;
  LstmF32(Rng& rng, int in, int hid) : I(in), H(hid) {
    const size_t g = 4 * static_cast<size_t>(hid);
    wih = rng.f32(g * static_cast<size_t>(in), 0.6f);
    whh = rng.f32(g * static_cast<size_t>(hid), 1.5f / std::sqrt(static_cast<float>(hid)));
    bias = rng.f32(g, 0.4f);
    p = {in, hid, wih.data(), whh.data(), bias.data()};
  }
  // PyTorch's LSTM cell in float, the natural summation order
  void ref_step(const float* x, std::vector<float>& h, std::vector<float>& c) const {
    std::vector<float> g(4 * static_cast<size_t>(H));
    for (size_t r = 0; r < g.size(); ++r) {
      float a = 0.0f, b = 0.0f;
      for (int k = 0; k < I; ++k) a += wih[r * static_cast<size_t>(I) + static_cast<size_t>(k)] * x[k];
      for (int k = 0; k < H; ++k) b += whh[r * static_cast<size_t>(H) + static_cast<size_t>(k)] * h[static_cast<size_t>(k)];
      g[r] = a + bias[r] + b;
    }
    for (size_t j = 0; j < static_cast<size_t>(H); ++j) {
      const size_t Hs = static_cast<size_t>(H);
      const float i = sigmoidf_ref(g[j]), f = sigmoidf_ref(g[Hs + j]), gg = std::tanh(g[2 * Hs + j]),
                  o = sigmoidf_ref(g[3 * Hs + j]);
      c[j] = f * c[j] + i * gg;
      h[j] = o * std::tanh(c[j]);
    }
  }
};

struct GruF32 {
  int I, H;
  std::vector<float> wih, whh, bih, bhh;
  armloop_nn_gru_f32_params p;
  GruF32(Rng& rng, int in, int hid) : I(in), H(hid) {
    const size_t g = 3 * static_cast<size_t>(hid);
    wih = rng.f32(g * static_cast<size_t>(in), 0.6f);
    whh = rng.f32(g * static_cast<size_t>(hid), 1.5f / std::sqrt(static_cast<float>(hid)));
    bih = rng.f32(g, 0.4f);
    bhh = rng.f32(g, 0.4f);
    p = {in, hid, wih.data(), whh.data(), bih.data(), bhh.data()};
  }
  void ref_step(const float* x, std::vector<float>& h) const {
    const size_t Hs = static_cast<size_t>(H);
    std::vector<float> gx(3 * Hs), gh(3 * Hs);
    for (size_t r = 0; r < 3 * Hs; ++r) {
      float a = 0.0f, b = 0.0f;
      for (int k = 0; k < I; ++k) a += wih[r * static_cast<size_t>(I) + static_cast<size_t>(k)] * x[k];
      for (int k = 0; k < H; ++k) b += whh[r * Hs + static_cast<size_t>(k)] * h[static_cast<size_t>(k)];
      gx[r] = a + bih[r];
      gh[r] = b + bhh[r];
    }
    for (size_t j = 0; j < Hs; ++j) {
      const float r = sigmoidf_ref(gx[j] + gh[j]);
      const float z = sigmoidf_ref(gx[Hs + j] + gh[Hs + j]);
      const float n = std::tanh(gx[2 * Hs + j] + r * gh[2 * Hs + j]);
      h[j] = (1.0f - z) * n + z * h[j];
    }
  }
};

// ---- int8 layers -----------------------------------------------------------------

struct LstmS8 {
  int I, H;
  QuantRows ih, hh;
  armloop_nn_lstm_s8_params p;
  LstmS8(Rng& rng, int in, int hid, double s_x) : I(in), H(hid) {
    ih = make_quant_rows(rng, 4 * hid, in, s_x, kQ11, 0.8, 1.0, true);
    hh = make_quant_rows(rng, 4 * hid, hid, kSh, kQ11, 3.0 / std::sqrt(static_cast<double>(hid)), 0.0, false);
    p = {in, hid, ih.w.data(), hh.w.data(), ih.bias.data(), ih.mult.data(), ih.shift.data(), hh.mult.data(),
         hh.shift.data()};
  }
  // docs/nn_runtime.md, lstm_step_s8, in int64
  void ref_step(const int8_t* x, std::vector<int8_t>& h, std::vector<int16_t>& c) const {
    const size_t Hs = static_cast<size_t>(H);
    const std::vector<int64_t> ax = ref_matvec(ih.w.data(), ih.bias.data(), 4 * H, I, x);
    const std::vector<int64_t> ah = ref_matvec(hh.w.data(), nullptr, 4 * H, H, h.data());
    std::vector<int64_t> g(4 * Hs);
    for (size_t r = 0; r < 4 * Hs; ++r)
      g[r] = ref_sat16(ref_requantize(ax[r], ih.mult[r], ih.shift[r]) + ref_requantize(ah[r], hh.mult[r], hh.shift[r]));
    for (size_t j = 0; j < Hs; ++j) {
      const int64_t i = ref_sigmoid_q15(g[j]), f = ref_sigmoid_q15(g[Hs + j]), gg = ref_tanh_q15(g[2 * Hs + j]),
                    o = ref_sigmoid_q15(g[3 * Hs + j]);
      const int64_t c_new = ref_sat16(ref_rshift_round(f * c[j], 15) + ref_rshift_round(i * gg, 19));
      const int64_t h15 = ref_rshift_round(o * ref_tanh_q15(c_new), 15);
      c[j] = static_cast<int16_t>(c_new);
      h[j] = static_cast<int8_t>(ref_sat8(ref_rshift_round(h15, 8)));
    }
  }
};

struct GruS8 {
  int I, H;
  QuantRows ih, hh;
  armloop_nn_gru_s8_params p;
  GruS8(Rng& rng, int in, int hid, double s_x) : I(in), H(hid) {
    ih = make_quant_rows(rng, 3 * hid, in, s_x, kQ11, 0.8, 0.5, true);
    hh = make_quant_rows(rng, 3 * hid, hid, kSh, kQ11, 3.0 / std::sqrt(static_cast<double>(hid)), 0.5, true);
    p = {in, hid, ih.w.data(), hh.w.data(), ih.bias.data(), hh.bias.data(), ih.mult.data(), ih.shift.data(),
         hh.mult.data(), hh.shift.data()};
  }
  // docs/nn_runtime.md, gru_step_s8, in int64
  void ref_step(const int8_t* x, std::vector<int16_t>& h15) const {
    const size_t Hs = static_cast<size_t>(H);
    std::vector<int8_t> hq(Hs);
    for (size_t j = 0; j < Hs; ++j) hq[j] = static_cast<int8_t>(ref_sat8(ref_rshift_round(h15[j], 8)));
    const std::vector<int64_t> ax = ref_matvec(ih.w.data(), ih.bias.data(), 3 * H, I, x);
    const std::vector<int64_t> ah = ref_matvec(hh.w.data(), hh.bias.data(), 3 * H, H, hq.data());
    std::vector<int64_t> gx(3 * Hs), gh(3 * Hs);
    for (size_t r = 0; r < 3 * Hs; ++r) {
      gx[r] = ref_requantize(ax[r], ih.mult[r], ih.shift[r]);
      gh[r] = ref_requantize(ah[r], hh.mult[r], hh.shift[r]);
    }
    for (size_t j = 0; j < Hs; ++j) {
      const int64_t r = ref_sigmoid_q15(ref_sat16(gx[j] + gh[j]));
      const int64_t z = ref_sigmoid_q15(ref_sat16(gx[Hs + j] + gh[Hs + j]));
      const int64_t n = ref_tanh_q15(ref_sat16(gx[2 * Hs + j] + ref_rshift_round(r * ref_sat16(gh[2 * Hs + j]), 15)));
      h15[j] = static_cast<int16_t>(ref_sat(n + ref_rshift_round(z * (h15[j] - n), 15), -32767, 32767));
    }
  }
};

// ---- whole networks -------------------------------------------------------------

struct Norm {
  std::vector<double> in_mean, in_inv_std, out_mean, out_std;
  Norm(Rng& rng, int in, int out) {
    for (int i = 0; i < in; ++i) {
      in_mean.push_back(rng.uniform(-0.5, 0.5));
      in_inv_std.push_back(1.0 / rng.uniform(0.5, 2.0));
    }
    for (int i = 0; i < out; ++i) {
      out_mean.push_back(rng.uniform(-2.0, 2.0));
      out_std.push_back(rng.uniform(5.0, 40.0));
    }
  }
};

struct NetF32 {
  armloop_nn_cell cell;
  int I, H, F, O;
  Norm norm;
  std::unique_ptr<LstmF32> lstm;
  std::unique_ptr<GruF32> gru;
  std::vector<float> fcw, fcb, hw, hb;
  armloop_nn_rnn_f32_model m{};
  NetF32(Rng& rng, armloop_nn_cell c, int in, int hid, int fc, int out)
      : cell(c), I(in), H(hid), F(fc), O(out), norm(rng, in, out) {
    if (c == ARMLOOP_NN_CELL_LSTM)
      lstm = std::make_unique<LstmF32>(rng, in, hid);
    else
      gru = std::make_unique<GruF32>(rng, in, hid);
    fcw = rng.f32(static_cast<size_t>(fc) * static_cast<size_t>(hid), 2.0f / std::sqrt(static_cast<float>(hid)));
    fcb = rng.f32(static_cast<size_t>(fc), 0.2f);
    hw = rng.f32(static_cast<size_t>(out) * static_cast<size_t>(fc), 2.0f / std::sqrt(static_cast<float>(fc)));
    hb = rng.f32(static_cast<size_t>(out), 0.2f);
    m.name = "test_f32";
    m.cell = c;
    m.input_size = in;
    m.hidden_size = hid;
    m.fc_size = fc;
    m.output_size = out;
    m.input_mean = norm.in_mean.data();
    m.input_inv_std = norm.in_inv_std.data();
    m.output_mean = norm.out_mean.data();
    m.output_std = norm.out_std.data();
    m.lstm = lstm ? &lstm->p : nullptr;
    m.gru = gru ? &gru->p : nullptr;
    m.fc = {hid, fc, fcw.data(), fcb.data()};
    m.head = {fc, out, hw.data(), hb.data()};
  }
};

struct NetS8 {
  armloop_nn_cell cell;
  int I, H, F, O;
  Norm norm;
  double s_x, s_fc;
  std::unique_ptr<LstmS8> lstm;
  std::unique_ptr<GruS8> gru;
  QuantRows fc, head;
  std::vector<double> head_out_scale;
  armloop_nn_rnn_s8_model m{};
  NetS8(Rng& rng, armloop_nn_cell c, int in, int hid, int fcn, int out)
      : cell(c), I(in), H(hid), F(fcn), O(out), norm(rng, in, out), s_x(3.0 / 127.0), s_fc(1.5 / 127.0) {
    if (c == ARMLOOP_NN_CELL_LSTM)
      lstm = std::make_unique<LstmS8>(rng, in, hid, s_x);
    else
      gru = std::make_unique<GruS8>(rng, in, hid, s_x);
    fc = make_quant_rows(rng, fcn, hid, kSh, s_fc, 2.0 / std::sqrt(static_cast<double>(hid)), 0.2, true);
    head = make_quant_rows(rng, out, fcn, s_fc, 1.0, 2.0 / std::sqrt(static_cast<double>(fcn)), 0.2, true);
    for (int j = 0; j < out; ++j) head_out_scale.push_back(s_fc * head.s_w[static_cast<size_t>(j)]);
    m.name = "test_s8";
    m.cell = c;
    m.input_size = in;
    m.hidden_size = hid;
    m.fc_size = fcn;
    m.output_size = out;
    m.input_mean = norm.in_mean.data();
    m.input_inv_std = norm.in_inv_std.data();
    m.output_mean = norm.out_mean.data();
    m.output_std = norm.out_std.data();
    m.input_scale = s_x;
    m.head_out_scale = head_out_scale.data();
    m.lstm = lstm ? &lstm->p : nullptr;
    m.gru = gru ? &gru->p : nullptr;
    m.fc = {hid, fcn, fc.w.data(), fc.bias.data(), fc.mult.data(), fc.shift.data()};
    m.head = {fcn, out, head.w.data(), head.bias.data(), nullptr, nullptr};
  }
};

// The int8 network, docs/nn_runtime.md "The whole s8 network", streamed.
struct RefS8 {
  const NetS8& net;
  std::vector<int8_t> h_q;
  std::vector<int16_t> c, h15;
  explicit RefS8(const NetS8& n)
      : net(n), h_q(static_cast<size_t>(n.H)), c(static_cast<size_t>(n.H)), h15(static_cast<size_t>(n.H)) {}
  static int8_t quantize_input(double x, double mean, double inv_std, double s_x) {
    const double z = (x - mean) * inv_std;
    const double v = z / s_x;
    return static_cast<int8_t>(std::min(std::max(std::floor(v + 0.5), -128.0), 127.0));
  }
  void step(const double* x, std::vector<double>& tau, std::vector<int32_t>& acc) {
    std::vector<int8_t> xq(static_cast<size_t>(net.I));
    for (size_t i = 0; i < xq.size(); ++i)
      xq[i] = quantize_input(x[i], net.norm.in_mean[i], net.norm.in_inv_std[i], net.s_x);
    std::vector<int8_t> hin(static_cast<size_t>(net.H));
    if (net.lstm) {
      net.lstm->ref_step(xq.data(), h_q, c);
      hin = h_q;
    } else {
      net.gru->ref_step(xq.data(), h15);
      for (size_t j = 0; j < hin.size(); ++j) hin[j] = static_cast<int8_t>(ref_sat8(ref_rshift_round(h15[j], 8)));
    }
    const std::vector<int64_t> fa = ref_matvec(net.fc.w.data(), net.fc.bias.data(), net.F, net.H, hin.data());
    std::vector<int8_t> fq(static_cast<size_t>(net.F));
    for (size_t j = 0; j < fq.size(); ++j)
      fq[j] = static_cast<int8_t>(ref_sat8(ref_requantize(fa[j], net.fc.mult[j], net.fc.shift[j])));
    const std::vector<int64_t> ha = ref_matvec(net.head.w.data(), net.head.bias.data(), net.O, net.F, fq.data());
    tau.resize(static_cast<size_t>(net.O));
    acc.resize(static_cast<size_t>(net.O));
    for (size_t j = 0; j < acc.size(); ++j) {
      acc[j] = static_cast<int32_t>(ha[j]);
      tau[j] = static_cast<double>(acc[j]) * net.head_out_scale[j] * net.norm.out_std[j] + net.norm.out_mean[j];
    }
  }
};

// The float32 network in float (the PyTorch equations), normalisation in double.
struct RefF32 {
  const NetF32& net;
  std::vector<float> h, c;
  explicit RefF32(const NetF32& n) : net(n), h(static_cast<size_t>(n.H)), c(static_cast<size_t>(n.H)) {}
  void step(const double* x, std::vector<double>& tau) {
    std::vector<float> z(static_cast<size_t>(net.I));
    for (size_t i = 0; i < z.size(); ++i)
      z[i] = static_cast<float>((x[i] - net.norm.in_mean[i]) * net.norm.in_inv_std[i]);
    if (net.lstm)
      net.lstm->ref_step(z.data(), h, c);
    else
      net.gru->ref_step(z.data(), h);
    std::vector<float> f(static_cast<size_t>(net.F));
    for (size_t r = 0; r < f.size(); ++r) {
      float s = 0.0f;
      for (size_t k = 0; k < h.size(); ++k) s += net.fcw[r * h.size() + k] * h[k];
      f[r] = s + net.fcb[r];
    }
    tau.resize(static_cast<size_t>(net.O));
    for (size_t r = 0; r < tau.size(); ++r) {
      float s = 0.0f;
      for (size_t k = 0; k < f.size(); ++k) s += net.hw[r * f.size() + k] * f[k];
      tau[r] = static_cast<double>(s + net.hb[r]) * net.norm.out_std[r] + net.norm.out_mean[r];
    }
  }
};

// Smooth, arm-like raw features (rad, rad/s, rad/s^2) at step t.
inline void features(int t, double* x, int n) {
  const double w = 2.0 * 3.14159265358979323846 * 1e-3 * t;
  for (int i = 0; i < n; ++i) x[i] = (1.0 + 0.5 * i) * std::sin((1.0 + 0.37 * i) * w + 0.3 * i);
}

}  // namespace nntest
