// Each CASG module against a naive CPU loop, and Vulkan against the CPU backend.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "core/error.hpp"
#include "kernels/ar_feedback.hpp"
#include "kernels/reparameterize.hpp"
#include "kernels/transpose.hpp"
#include "model/one_step_error.hpp"
#include "model/pipeline.hpp"
#include "model/quantize.hpp"
#include "motion/features.hpp"
#include "motion/rotations.hpp"
#include "tests/model/casg_helpers.hpp"

using namespace casg;
using namespace casg::model;
using casg::test::randn;
using casg::test::rel_err;

namespace {

double elu(double x) { return x > 0 ? x : std::expm1(x); }
double sigm(double x) { return 1 / (1 + std::exp(-x)); }

// y = W x + b for PyTorch [out, in] W.
std::vector<double> lin(const HostParams& p, const std::string& name,
                        const std::vector<double>& x) {
  const HostParam& w = p.at(name + ".weight");
  const auto& b = p.at(name + ".bias").data;
  const int64_t out = w.shape[0], in = w.shape[1];
  std::vector<double> y(out);
  for (int64_t o = 0; o < out; ++o) {
    double s = b[o];
    for (int64_t i = 0; i < in; ++i) s += double(w.data[o * in + i]) * x[i];
    y[o] = s;
  }
  return y;
}

std::vector<double> gru_cell(const HostParams& p, const std::string& name, int l,
                             const std::vector<double>& x, const std::vector<double>& h) {
  const std::string k = std::to_string(l);
  const HostParam& wih = p.at(name + ".weight_ih_l" + k);
  const auto& whh = p.at(name + ".weight_hh_l" + k).data;
  const auto& bih = p.at(name + ".bias_ih_l" + k).data;
  const auto& bhh = p.at(name + ".bias_hh_l" + k).data;
  const int64_t H = int64_t(h.size()), in = wih.shape[1];
  std::vector<double> gi(3 * H), gh(3 * H), out(H);
  for (int64_t o = 0; o < 3 * H; ++o) {
    double a = bih[o], c = bhh[o];
    for (int64_t i = 0; i < in; ++i) a += double(wih.data[o * in + i]) * x[i];
    for (int64_t i = 0; i < H; ++i) c += double(whh[o * H + i]) * h[i];
    gi[o] = a;
    gh[o] = c;
  }
  for (int64_t j = 0; j < H; ++j) {
    const double r = sigm(gi[j] + gh[j]), z = sigm(gi[H + j] + gh[H + j]);
    const double n = std::tanh(gi[2 * H + j] + r * gh[2 * H + j]);
    out[j] = (1 - z) * n + z * h[j];
  }
  return out;
}

struct Tiny {
  CasgModel m;
  Tiny(uint32_t seed = 5)
      : m(init_model(test::tiny_config(), test::tiny_skeleton(4, 40, seed, 5), seed)) {}
};

}  // namespace

TEST(CasgArFeedback, StepMatchesIntegrateRootAndBackends) {
  // Random predictions through ar_step for a few frames on both backends, against a double
  // loop with motion::integrate_root.
  ArDims d;
  d.B = 2;
  d.Dp = 6 + 15 * 2;
  d.Dpred = 15 + 15 * 2;
  d.A = 3;
  d.S = 2;
  d.Kp = (d.Dp + d.A + d.S + 3) / 4 * 4;
  d.H = 4;
  d.Ta = 5;
  d.T = 5;
  std::vector<float> stats;
  const auto im = randn(d.Dp, 1), is = randn(d.Dp, 2), om = randn(d.Dpred, 3, 0.3f),
             os = randn(d.Dpred, 4);
  stats.insert(stats.end(), im.begin(), im.end());
  for (float v : is) stats.push_back(0.5f + std::abs(v));
  stats.insert(stats.end(), om.begin(), om.end());
  for (float v : os) stats.push_back(0.5f + std::abs(v));
  std::vector<float> consts = stats;
  consts.push_back(5);
  consts.push_back(5);
  const auto audio = randn(d.B * d.A * d.Ta, 5), z = randn(d.B * d.S, 6);
  std::vector<std::vector<float>> preds;
  for (int t = 0; t < d.T; ++t) preds.push_back(randn(d.B * d.Dpred, 10 + t));

  std::vector<std::vector<float>> motion_out, xin_out;
  for (Context ctx : {Context::cpu(), Context::vulkan()}) {
    ArBuffers b;
    b.consts = ctx.from({int64_t(consts.size())}, consts);
    b.audio = ctx.from({d.B, d.A, d.Ta}, audio);
    b.z = ctx.from({d.B, d.S}, z);
    b.motion = ctx.zeros({d.T, d.B, d.Dm()});
    b.poses = ctx.zeros({d.T, d.B, d.Dp});
    b.x_in = ctx.zeros({d.B, d.Kp});
    b.gru_in = ctx.zeros({d.B, d.H + d.Kp});
    std::vector<Tensor> pt;
    for (int t = 0; t < d.T; ++t) {
      pt.push_back(ctx.from({d.B, d.Dpred}, preds[t]));
      ar_step(ctx, d, b, pt.back(), t);
    }
    motion_out.push_back(ctx.read(b.motion));
    xin_out.push_back(ctx.read(b.x_in));
    // gru_in's column block equals x_in.
    const auto g = ctx.read(b.gru_in);
    for (int64_t bb = 0; bb < d.B; ++bb)
      for (int64_t i = 0; i < d.Kp; ++i)
        ASSERT_EQ(g[bb * (d.H + d.Kp) + d.H + i], xin_out.back()[bb * d.Kp + i]);
  }
  EXPECT_LT(rel_err(motion_out[1], motion_out[0]), 1e-5);
  EXPECT_LT(rel_err(xin_out[1], xin_out[0]), 1e-5);

  // Double-precision reference.
  for (int64_t bb = 0; bb < d.B; ++bb) {
    motion::RootState root;
    for (int t = 0; t < d.T; ++t) {
      std::vector<double> raw(d.Dpred);
      for (int64_t i = 0; i < d.Dpred; ++i)
        raw[i] = double(preds[t][bb * d.Dpred + i]) * stats[2 * d.Dp + d.Dpred + i] +
                 stats[2 * d.Dp + i];
      if (t > 0)
        root = motion::integrate_root(root, {raw[9], raw[10], raw[11]}, {raw[12], raw[13], raw[14]},
                                      d.dt);
      const float* row = motion_out[0].data() + (t * d.B + bb) * d.Dm();
      for (int k = 0; k < 3; ++k)
        EXPECT_NEAR(row[k], root.position[k], 1e-4 * (1 + std::abs(root.position[k])));
      double two[6];
      motion::quat_to_two_axis(root.rotation, two);
      for (int k = 0; k < 6; ++k) EXPECT_NEAR(row[3 + k], two[k], 1e-4);
      for (int64_t i = 9; i < d.Dpred; ++i)
        EXPECT_NEAR(row[i], raw[i], 1e-4 * (1 + std::abs(raw[i])));
    }
    // The last step assembled the next input: renormalised pose | audio (clamped frame) | z | 0.
    const float* x = xin_out[0].data() + bb * d.Kp;
    const float* row = motion_out[0].data() + ((d.T - 1) * d.B + bb) * d.Dm();
    for (int64_t i = 0; i < d.Dp; ++i)
      EXPECT_NEAR(x[i], (row[9 + i] - stats[i]) / stats[d.Dp + i], 1e-4);
    for (int64_t a = 0; a < d.A; ++a)
      EXPECT_EQ(x[d.Dp + a], audio[(bb * d.A + a) * d.Ta + d.Ta - 1]);
    for (int64_t s = 0; s < d.S; ++s) EXPECT_EQ(x[d.Dp + d.A + s], z[bb * d.S + s]);
    for (int64_t i = d.Dp + d.A + d.S; i < d.Kp; ++i) EXPECT_EQ(x[i], 0.0f);
  }
}

TEST(CasgModelOps, TransposeAndReparameterize) {
  const auto x = randn(2 * 3 * 5, 1), eps = randn(2 * 4, 2), st = randn(2 * 8, 3);
  std::vector<std::vector<float>> tr, zs;
  for (Context ctx : {Context::cpu(), Context::vulkan()}) {
    Tensor xt = ctx.from({2, 3, 5}, x), yt = ctx.zeros({2, 5, 3});
    transpose(ctx, xt, yt);
    tr.push_back(ctx.read(yt));
    Tensor s = ctx.from({2, 8}, st), e = ctx.from({2, 4}, eps), z = ctx.zeros({2, 4});
    reparameterize(ctx, s, e, 0.7f, z);
    zs.push_back(ctx.read(z));
  }
  for (int b = 0; b < 2; ++b)
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 5; ++c) EXPECT_EQ(tr[0][(b * 5 + c) * 3 + r], x[(b * 3 + r) * 5 + c]);
  EXPECT_EQ(tr[1], tr[0]);
  for (int b = 0; b < 2; ++b)
    for (int s = 0; s < 4; ++s)
      EXPECT_NEAR(zs[0][b * 4 + s],
                  st[b * 8 + s] + 0.7 * std::exp(0.5 * st[b * 8 + 4 + s]) * eps[b * 4 + s], 1e-5);
  EXPECT_LT(rel_err(zs[1], zs[0]), 1e-6);
}

TEST(CasgAudioEncoder, MatchesNaiveLoop) {
  Tiny t;
  const ModelConfig& c = t.m.config;
  const int64_t B = 2, T = 12, F = c.mel_features(), C = c.audio_channels, A = c.audio_dim,
                K = c.audio_kernel, pad = c.audio_pad();
  const auto x = randn(B * F * T, 7);
  const HostParams& p = t.m.params;
  // Naive: conv k1 + ELU, conv K replicate + ELU, linear + ELU.
  std::vector<float> want(B * A * T);
  for (int64_t b = 0; b < B; ++b) {
    std::vector<std::vector<double>> h1(T, std::vector<double>(C)), h2(T, std::vector<double>(C));
    for (int64_t s = 0; s < T; ++s) {
      std::vector<double> col(F);
      for (int64_t f = 0; f < F; ++f) col[f] = x[(b * F + f) * T + s];
      const HostParam& w = p.at("audio_low.conv1.weight");
      for (int64_t o = 0; o < C; ++o) {
        double v = p.at("audio_low.conv1.bias").data[o];
        for (int64_t f = 0; f < F; ++f) v += w.data[o * F + f] * col[f];
        h1[s][o] = elu(v);
      }
    }
    const HostParam& w2 = p.at("audio_low.conv2.weight");
    for (int64_t s = 0; s < T; ++s)
      for (int64_t o = 0; o < C; ++o) {
        double v = p.at("audio_low.conv2.bias").data[o];
        for (int64_t i = 0; i < C; ++i)
          for (int64_t k = 0; k < K; ++k) {
            const int64_t src = std::clamp<int64_t>(s + k - pad, 0, T - 1);
            v += w2.data[(o * C + i) * K + k] * h1[src][i];
          }
        h2[s][o] = elu(v);
      }
    for (int64_t s = 0; s < T; ++s) {
      const auto y = lin(p, "audio_low.linear", h2[s]);
      for (int64_t a = 0; a < A; ++a) want[(b * A + a) * T + s] = float(elu(y[a]));
    }
  }
  for (Context ctx : {Context::cpu(), Context::vulkan()}) {
    const AudioEncoderWeights w = pack_audio_encoder(ctx, p, c);
    Tensor xt = ctx.from({B, F, T}, x), out = ctx.zeros({B, A, T});
    audio_low_forward(ctx, w, xt, pad, out);
    EXPECT_LT(rel_err(ctx.read(out), want), 1e-5);
  }
}

TEST(CasgAudioEncoder, FrontEndFrameCounts) {
  const ModelConfig c = preset_config("casg-small");
  const auto s = test::sine_audio(2.0, 16000, 1);
  const auto f = audio_features(s, c);
  EXPECT_EQ(int64_t(f.size()), 60 * c.mel_features());
  EXPECT_EQ(motion_frame_count(size_t(68.8333 * 16000), c), 2065);
  // A window of rows equals the same rows of the whole.
  const int64_t Tm = mel_frame_count(s.size(), c);
  const auto all = mel_energy_frames(s.data(), s.size(), 0, Tm, c);
  const auto part = mel_energy_frames(s.data(), s.size(), 37, 20, c);
  std::vector<float> ref(all.begin() + 37 * c.mel_features(), all.begin() + 57 * c.mel_features());
  EXPECT_LT(rel_err(part, ref), 1e-6);
}

TEST(CasgGestureEncoder, VulkanMatchesCpuAndStyleMatters) {
  Tiny t;
  const motion::Motion style = test::tiny_skeleton(4, 30, 11, 5);
  const motion::Motion style2 = test::tiny_skeleton(4, 30, 12, 5);
  std::vector<std::vector<float>> zs;
  for (Context ctx : {Context::cpu(), Context::vulkan()}) {
    const PackedModel pm = pack_model(ctx, t.m);
    GenerateOptions opt;
    Tensor z = style_codes(ctx, pm, {&style, &style2, nullptr}, opt);
    zs.push_back(ctx.read(z));
  }
  EXPECT_LT(rel_err(zs[1], zs[0]), 1e-4);
  const int64_t S = t.m.config.style_dim;
  std::vector<float> a(zs[0].begin(), zs[0].begin() + S),
      b(zs[0].begin() + S, zs[0].begin() + 2 * S);
  EXPECT_GT(rel_err(a, b), 1e-3);
  for (int64_t s = 0; s < S; ++s)
    EXPECT_EQ(zs[0][2 * S + s], 0.0f);  // default style of an untrained model
}

// The temporal SEM (two codes per window, two layers: h0 through the [B, L, H] transpose) and
// a version-1 single-code one.
TEST(CasgSem, VulkanMatchesCpu) {
  for (bool single_code : {false, true}) {
    ModelConfig cfg = test::tiny_config();
    cfg.sem_layers = 2;
    cfg.sem_single_code = single_code;
    if (single_code) cfg.sem_stride = cfg.sem_window;
    const CasgModel m = init_model(cfg, test::tiny_skeleton(4, 40, 5, 5), 5);
    const ModelConfig& c = m.config;
    const int64_t W = c.sem_window, B = 3, Dp = c.pose_dims();
    const auto x = randn(W * B * Dp, 9);
    std::vector<std::vector<float>> outs, idx;
    for (Context ctx : {Context::cpu(), Context::vulkan()}) {
      const SemWeights w = pack_sem(ctx, m.params, c);
      SemScratch s = sem_scratch(ctx, w, B);
      Tensor xt = ctx.from({W, B, Dp}, x), dec = ctx.zeros({W, B, Dp});
      sem_forward(ctx, w, xt, s, dec);
      outs.push_back(ctx.read(dec));
      idx.push_back(ctx.read(s.indices));
    }
    EXPECT_EQ(idx[0].size(), size_t(B * c.sem_codes_per_window()));
    EXPECT_EQ(idx[0], idx[1]) << single_code;
    EXPECT_LT(rel_err(outs[1], outs[0]), 1e-4) << single_code;
  }
}

// A window that is itself the decode of a code sequence comes back as that sequence and that
// window. The SEM is built so its decode is known: GRUs whose update gates are shut (z ≈ 0,
// recurrent weights 0) give h_t = tanh(W_in x_t), the codebook is 0.5 · one-hot, the encoder
// and decoder pass dimensions straight through. So frame t of a code sequence's decode is
// tanh(0.5 · Σ_s U[t, s] one-hot(code s)) (U the upsampling), and the encoder maps each r-frame
// segment of it back nearest to its own code (U weighs it most there): any slip in the pooling,
// the code layout [S·B] or the upsampling breaks it.
TEST(CasgSem, RoundTripsADecodedCodeSequence) {
  for (const std::string upsample : {"hold", "linear"}) {
    ModelConfig c = test::tiny_config();
    c.sem_upsample = upsample;
    c.sem_hidden = c.sem_latent = c.sem_codes = 4;
    c.sem_layers = 1;
    c.sem_window = 8;
    c.sem_stride = 2;
    CasgModel m = init_model(c, test::tiny_skeleton(4, 40, 5, 5), 5);
    c = m.config;  // the skeleton's joints
    const int64_t H = 4, Dp = c.pose_dims(), W = c.sem_window, r = c.sem_stride, S = W / r, B = 3;
    const auto set = [&](const std::string& name,
                         const std::function<float(int64_t, int64_t)>& value) {
      HostParam& p = m.params.at(name);
      const int64_t cols = p.shape.size() > 1 ? p.shape[1] : 1;
      for (int64_t i = 0; i < int64_t(p.data.size()); ++i)
        p.data[size_t(i)] = value(i / cols, i % cols);
    };
    const auto zero = [](int64_t, int64_t) { return 0.0f; };
    for (const std::string gru : {"sem.encoder.gru", "sem.decoder.gru"}) {
      set(gru + ".weight_ih_l0", [&](int64_t row, int64_t col) {
        return row >= 2 * H && row - 2 * H == col ? 1.0f : 0.0f;
      });
      set(gru + ".weight_hh_l0", zero);
      set(gru + ".bias_ih_l0",
          [&](int64_t row, int64_t) { return row >= H && row < 2 * H ? -30.0f : 0.0f; });
      set(gru + ".bias_hh_l0", zero);
    }
    for (const std::string lin : {"sem.encoder.latent", "sem.decoder.output"}) {
      set(lin + ".weight", [](int64_t row, int64_t col) { return row == col ? 1.0f : 0.0f; });
      set(lin + ".bias", zero);
    }
    set("sem.codebook", [](int64_t row, int64_t col) { return row == col ? 0.5f : 0.0f; });
    const std::vector<std::vector<int>> codes = {{0, 1, 2, 3}, {3, 3, 0, 1}, {2, 0, 0, 2}};
    const std::vector<float> U = sem_upsample_matrix(W, r, upsample == "linear");
    std::vector<float> window(size_t(W * B * Dp), 0.0f);
    for (int64_t b = 0; b < B; ++b)
      for (int64_t t = 0; t < W; ++t) {
        float* x = window.data() + (t * B + b) * Dp;
        for (int64_t k = 0; k < S; ++k)
          x[codes[size_t(b)][size_t(k)]] += 0.5f * U[size_t(t * S + k)];
        for (int64_t i = 0; i < H; ++i) x[i] = std::tanh(x[i]);
      }
    for (Context ctx : {Context::cpu(), Context::vulkan()}) {
      const SemWeights w = pack_sem(ctx, m.params, c);
      SemScratch s = sem_scratch(ctx, w, B);
      Tensor x = ctx.from({W, B, Dp}, window), dec = ctx.zeros({W, B, Dp});
      sem_forward(ctx, w, x, s, dec);
      const std::vector<float> idx = ctx.read(s.indices), y = ctx.read(dec);
      for (int64_t b = 0; b < B; ++b)
        for (int64_t k = 0; k < S; ++k)
          EXPECT_EQ(idx[size_t(k * B + b)], float(codes[size_t(b)][size_t(k)]))
              << upsample << " " << b << " " << k;
      EXPECT_LT(rel_err(y, window), 1e-5) << upsample;
    }
  }
}

// Rows sum to 1; hold is one-hot per segment; linear is 1 at each code's segment centre (r odd)
// and moves by 1 / r a frame between centres.
TEST(CasgSem, UpsampleMatrices) {
  for (int64_t r : {1, 2, 3, 4, 8}) {
    const int64_t W = 4 * r, S = 4;
    for (bool linear : {false, true}) {
      const std::vector<float> U = sem_upsample_matrix(W, r, linear);
      for (int64_t t = 0; t < W; ++t) {
        double sum = 0;
        for (int64_t s = 0; s < S; ++s) sum += U[size_t(t * S + s)];
        EXPECT_NEAR(sum, 1.0, 1e-6) << r << " " << t;
        if (!linear) EXPECT_EQ(U[size_t(t * S + t / r)], 1.0f);
      }
    }
    const std::vector<float> U = sem_upsample_matrix(W, r, true);
    if (r % 2 == 1)
      for (int64_t s = 0; s < S; ++s) EXPECT_NEAR(U[size_t((s * r + r / 2) * S + s)], 1.0f, 1e-6);
    for (int64_t t = r; t + 1 < W - r; ++t)  // between the first and last centres
      for (int64_t s = 0; s < S; ++s)
        EXPECT_LE(std::abs(U[size_t((t + 1) * S + s)] - U[size_t(t * S + s)]),
                  1.0f / float(r) + 1e-6);
  }
}

// The autoregressive loop (no SEM) against a step-by-step double loop.
TEST(CasgGenerator, LoopMatchesStepByStepReference) {
  Tiny t;
  const ModelConfig& c = t.m.config;
  const HostParams& p = t.m.params;
  const int64_t B = 2, T = 9, Dp = c.pose_dims(), Dq = c.prediction_dims(), A = c.audio_dim,
                S = c.style_dim, L = c.layers;
  const auto audio = randn(B * A * T, 21), z = randn(B * S, 22), seed = randn(B * Dp, 23, 0.5f);
  std::vector<float> stats;
  for (const char* n : {"norm.input.mean", "norm.input.std", "norm.output.mean", "norm.output.std"})
    stats.insert(stats.end(), p.at(n).data.begin(), p.at(n).data.end());
  const float* im = stats.data();
  const float* is = im + Dp;
  const float* om = is + Dp;
  const float* os = om + Dq;

  std::vector<std::vector<float>> results;
  for (Context ctx : {Context::cpu(), Context::vulkan()}) {
    const PackedModel pm = pack_model(ctx, t.m);
    Tensor zt = ctx.from({B, S}, z), st = ctx.from({B, Dp}, seed), at = ctx.from({B, A, T}, audio);
    ArSession s =
        ar_begin(ctx, pm.generator, &pm.sem, c, pm.stats, {float(T), float(T)}, zt, st, T, false);
    ar_run(ctx, pm.generator, &pm.sem, s, at);
    ctx.run();
    results.push_back(ctx.read(s.buf.motion));
  }
  EXPECT_LT(rel_err(results[1], results[0]), 1e-4);

  const int64_t Dm = Dq + 8;
  for (int64_t b = 0; b < B; ++b) {
    std::vector<double> x0(Dp + S);
    for (int64_t i = 0; i < Dp; ++i) x0[i] = seed[b * Dp + i];
    for (int64_t i = 0; i < S; ++i) x0[Dp + i] = z[b * S + i];
    std::vector<double> e = lin(p, "generator.cell.linear", x0);
    for (auto& v : e) v = elu(v);
    std::vector<std::vector<double>> h(L);
    for (int64_t l = 0; l < L; ++l) {
      h[l] = lin(p, "generator.cell.out" + std::to_string(l), e);
      for (auto& v : h[l]) v = std::tanh(v);
    }
    std::vector<double> pose(seed.begin() + b * Dp, seed.begin() + (b + 1) * Dp);
    motion::RootState root;
    double max_err = 0, max_val = 0;
    for (int64_t t = 0; t < T; ++t) {
      std::vector<double> x(pose);
      for (int64_t a = 0; a < A; ++a) x.push_back(audio[(b * A + a) * T + t]);
      for (int64_t i = 0; i < S; ++i) x.push_back(z[b * S + i]);
      std::vector<double> g = lin(p, "generator.input", x);
      for (auto& v : g) v = elu(v);
      g.insert(g.end(), x.begin(), x.end());
      for (int64_t l = 0; l < L; ++l)
        h[l] = gru_cell(p, "generator.gru", int(l), l == 0 ? g : h[l - 1], h[l]);
      std::vector<double> raw = lin(p, "generator.output", h[L - 1]);
      for (int64_t i = 0; i < Dq; ++i) raw[i] = raw[i] * os[i] + om[i];
      if (t > 0)
        root = motion::integrate_root(root, {raw[9], raw[10], raw[11]}, {raw[12], raw[13], raw[14]},
                                      1.0 / c.fps);
      double two[6];
      motion::quat_to_two_axis(root.rotation, two);
      for (int k = 0; k < 3; ++k) raw[k] = root.position[k];
      for (int k = 0; k < 6; ++k) raw[3 + k] = two[k];
      const float* row = results[0].data() + (t * B + b) * Dm;
      for (int64_t i = 0; i < Dq; ++i) {
        max_err = std::max(max_err, std::abs(row[i] - raw[i]));
        max_val = std::max(max_val, std::abs(raw[i]));
      }
      for (int64_t i = 0; i < Dp; ++i) pose[i] = (raw[9 + i] - im[i]) / is[i];
    }
    EXPECT_LT(max_err, 1e-4 * (1 + max_val)) << "item " << b;
  }
}

namespace {

std::vector<GeneratedMotion> run_generate(Context ctx, const CasgModel& m,
                                          const std::vector<std::vector<float>>& audio, bool sem,
                                          const motion::Motion* style = nullptr) {
  const PackedModel pm = pack_model(ctx, m);
  std::vector<GenerateInput> in;
  for (const auto& a : audio) in.push_back({a, style, "test"});
  GenerateOptions opt;
  opt.sem = sem;
  return generate(ctx, pm, in, opt);
}

}  // namespace

TEST(CasgPipeline, SemOnOffAndWeight) {
  Tiny t;
  const auto a = test::sine_audio(1.0, 16000, 3);
  const auto on = run_generate(Context::vulkan(), t.m, {a}, true);
  const auto off = run_generate(Context::vulkan(), t.m, {a}, false);
  const auto on_cpu = run_generate(Context::cpu(), t.m, {a}, true);
  const auto off_cpu = run_generate(Context::cpu(), t.m, {a}, false);
  EXPECT_LT(rel_err(on[0].rows, on_cpu[0].rows), 1e-5);
  EXPECT_LT(rel_err(off[0].rows, off_cpu[0].rows), 1e-5);
  ASSERT_EQ(on[0].frames, 30);
  // The first window [0, W) is refined when frame W - 1 is done: its root pose (integrated
  // before the refinement) is the same with and without SEM, its other columns are not.
  const int64_t W = t.m.config.sem_window, Dq = t.m.config.prediction_dims();
  double root_diff = 0, rest_diff = 0;
  for (int64_t f = 0; f < W; ++f)
    for (int64_t i = 0; i < Dq; ++i) {
      const double dlt = std::abs(on[0].rows[f * Dq + i] - off[0].rows[f * Dq + i]);
      (i < 9 ? root_diff : rest_diff) = std::max(i < 9 ? root_diff : rest_diff, dlt);
    }
  EXPECT_EQ(root_diff, 0.0);
  EXPECT_GT(rest_diff, 1e-3);
  EXPECT_GT(rel_err(on[0].rows, off[0].rows), 1e-4);
  // Weight 0 = off.
  CasgModel m0 = t.m;
  m0.config.sem_weight = 0;
  const auto w0 = run_generate(Context::vulkan(), m0, {a}, true);
  EXPECT_LT(rel_err(w0[0].rows, off[0].rows), 1e-6);
  // Refinement, not replacement: the generator is fed its own poses, so the whole root (columns
  // 0..14: pose and velocities) is the same with the SEM on, and the joint columns move by the
  // weight times the crossfaded SEM correction: half the weight, half the change.
  GenerateOptions half;
  half.sem_weight = 0.5f;
  Context ctx = Context::vulkan();
  const auto h = generate(ctx, pack_model(ctx, t.m), {{a, nullptr, "a"}}, half);
  double worst = 0, moved = 0;
  for (int64_t f = 0; f < on[0].frames; ++f)
    for (int64_t i = 0; i < Dq; ++i) {
      const size_t at = size_t(f * Dq + i);
      if (i < 15) {
        EXPECT_EQ(on[0].rows[at], off[0].rows[at]) << "frame " << f << " column " << i;
      }
      const double full = on[0].rows[at] - off[0].rows[at], part = h[0].rows[at] - off[0].rows[at];
      worst = std::max(worst, std::abs(part - 0.5 * full));
      moved = std::max(moved, std::abs(full));
    }
  EXPECT_GT(moved, 1e-3);
  EXPECT_LT(worst, 1e-4 * moved);
}

// Windows every hop frames: their crossfade weights rise from near 0, and where two windows
// cover a frame the weights sum to 1, for even and odd windows.
TEST(CasgPipeline, SemCrossfadeWeightsSumToOneWhereWindowsOverlap) {
  for (int64_t W : {4, 17, 32}) {
    const int64_t hop = W - W / 2, overlap = W - hop;
    EXPECT_LT(sem_crossfade(0, W, hop), 0.3f) << W;
    EXPECT_LT(sem_crossfade(W - 1, W, hop), 0.3f) << W;
    for (int64_t k = hop; k < W; ++k)
      EXPECT_NEAR(sem_crossfade(k, W, hop) + sem_crossfade(k - hop, W, hop), 1.0f, 1e-6)
          << W << " " << k;
    for (int64_t k = overlap; k < hop; ++k)
      EXPECT_EQ(sem_crossfade(k, W, hop), 1.0f) << W << " " << k;
  }
  EXPECT_EQ(sem_crossfade(0, 1, 1), 1.0f);  // one frame, no overlap
}

TEST(CasgPipeline, BatchOfThreeEqualsSingles) {
  Tiny t;
  const motion::Motion style = test::tiny_skeleton(4, 30, 11, 5);
  const std::vector<std::vector<float>> a = {test::sine_audio(1.0, 16000, 1),
                                             test::sine_audio(0.7, 16000, 2),
                                             test::sine_audio(1.3, 16000, 3)};
  for (Context ctx : {Context::vulkan(), Context::cpu()}) {
    const auto batch = run_generate(ctx, t.m, a, true, &style);
    ASSERT_EQ(batch.size(), 3u);
    for (size_t i = 0; i < 3; ++i) {
      const auto single = run_generate(ctx, t.m, {a[i]}, true, &style);
      EXPECT_EQ(batch[i].frames, single[0].frames);
      EXPECT_EQ(batch[i].frames, motion_frame_count(a[i].size(), t.m.config));
      EXPECT_LT(rel_err(batch[i].rows, single[0].rows), 1e-5) << "item " << i;
    }
  }
}

TEST(CasgPipeline, VulkanMatchesCpuOver300FramesCasgSmall) {
  const motion::Motion sk = test::tiny_skeleton(75, 40, 4, 5);
  const CasgModel m = init_model(preset_config("casg-small"), sk, 9);
  const auto a = test::sine_audio(10.0, 16000, 5);
  const auto vk = run_generate(Context::vulkan(), m, {a}, true, &sk);
  const auto cpu = run_generate(Context::cpu(), m, {a}, true, &sk);
  ASSERT_EQ(vk[0].frames, 300);
  const double e = rel_err(vk[0].rows, cpu[0].rows);
  EXPECT_LT(e, 1e-3);
  std::printf("casg-small, 300 frames: Vulkan vs CPU relative error %.3g\n", e);
}

// Weights stored in f16 or q8 (model/quantize.hpp): the Linear and GRU matrices whose rows are
// multiples of 4, nothing else; both backends see the same dequantised values, so they agree as
// closely as with f32, and the output stays near the f32 model's.
TEST(CasgPipeline, QuantisedWeightsAgreeAcrossBackends) {
  const motion::Motion sk = test::tiny_skeleton(75, 40, 4, 5);
  const CasgModel f32 = init_model(preset_config("casg-small"), sk, 9);
  const auto a = test::sine_audio(3.0, 16000, 5);
  const auto want = run_generate(Context::cpu(), f32, {a}, true, &sk);
  for (WeightFormat f : {WeightFormat::f16, WeightFormat::q8}) {
    CasgModel m = f32;
    const int n = quantize_params(m.params, f);
    int expected = 0;
    for (const auto& [name, p] : f32.params) {
      const bool gemv_weight = name.find(".weight") != std::string::npos && p.shape.size() == 2 &&
                               name.find("proj") == std::string::npos;
      EXPECT_EQ(quantizable(name, p), gemv_weight) << name;
      expected += gemv_weight;
      if (gemv_weight)
        EXPECT_TRUE(m.params.at(name).quantized) << name;
      else
        EXPECT_EQ(m.params.at(name).data, p.data) << name << " changed";
    }
    EXPECT_EQ(n, expected);
    const auto vk = run_generate(Context::vulkan(), m, {a}, true, &sk);
    const auto cpu = run_generate(Context::cpu(), m, {a}, true, &sk);
    ASSERT_EQ(vk[0].frames, cpu[0].frames);
    const double backends = rel_err(vk[0].rows, cpu[0].rows),
                 to_f32 = rel_err(cpu[0].rows, want[0].rows);
    EXPECT_LT(backends, 1e-3) << weight_format_name(f);
    EXPECT_GT(to_f32, 0.0) << weight_format_name(f) << ": the weights did not change";
    EXPECT_LT(to_f32, f == WeightFormat::f16 ? 1e-2 : 1e-1) << weight_format_name(f);
    std::printf("casg-small %s, %lld frames: Vulkan vs CPU %.3g, against f32 %.3g\n",
                weight_format_name(f), (long long)vk[0].frames, backends, to_f32);
  }
}

// The one-step error (model/one_step_error.hpp): zero for the model against itself, and on each
// backend small for f16 and larger, still small, for q8. The two backends agree on it: the same
// dequantised weights, the same states.
TEST(CasgPipeline, OneStepErrorOfQuantisedWeights) {
  const motion::Motion sk = test::tiny_skeleton(75, 40, 4, 5);
  const CasgModel f32 = init_model(preset_config("casg-small"), sk, 9);
  const auto a = test::sine_audio(2.0, 16000, 5);
  CasgModel f16 = f32, q8 = f32;
  quantize_params(f16.params, WeightFormat::f16);
  quantize_params(q8.params, WeightFormat::q8);
  std::vector<double> means;
  for (Context ctx : {Context::cpu(), Context::vulkan()}) {
    const PackedModel pf = pack_model(ctx, f32), ph = pack_model(ctx, f16),
                      pq = pack_model(ctx, q8);
    const OneStepError self = one_step_error(ctx, pf, pf, a, 40);
    EXPECT_EQ(self.frames, 40);
    EXPECT_EQ(self.max, 0.0);
    const OneStepError half = one_step_error(ctx, pf, ph, a, 40),
                       q = one_step_error(ctx, pf, pq, a, 40);
    EXPECT_GT(half.mean, 0.0);
    EXPECT_LT(half.max, 1e-3);
    EXPECT_GT(q.mean, half.mean);
    EXPECT_LT(q.max, 1e-2);
    EXPECT_EQ(one_step_error(ctx, pf, pq, a, 1000000).frames, 60);  // the whole clip
    means.push_back(q.mean);
    std::printf("casg-small one-step error on %s: f16 mean %.3g max %.3g, q8 mean %.3g max %.3g\n",
                ctx.is_cpu() ? "cpu" : "vulkan", half.mean, half.max, q.mean, q.max);
  }
  EXPECT_NEAR(means[0], means[1], 0.02 * means[0]);
}

TEST(CasgPipeline, StreamingEqualsOffline) {
  Tiny t;
  const auto a = test::sine_audio(2.3, 16000, 8);
  for (bool sem : {true, false}) {
    Context ctx = Context::vulkan();
    const PackedModel pm = pack_model(ctx, t.m);
    GenerateOptions opt;
    opt.sem = sem;
    const auto offline = generate(ctx, pm, {{a, nullptr, "a"}}, opt);
    StreamGenerator sg(ctx, pm, opt, nullptr);
    std::vector<float> rows;
    int64_t frames = 0;
    for (size_t at = 0; at < a.size(); at += 1234) {
      const size_t n = std::min<size_t>(1234, a.size() - at);
      const auto g = sg.push(a.data() + at, n);
      rows.insert(rows.end(), g.rows.begin(), g.rows.end());
      frames += g.frames;
      if (at > 16000) {
        EXPECT_GT(frames, 0);  // frames come out before the end
      }
    }
    const auto g = sg.finish();
    rows.insert(rows.end(), g.rows.begin(), g.rows.end());
    frames += g.frames;
    ASSERT_EQ(frames, offline[0].frames);
    EXPECT_LT(rel_err(rows, offline[0].rows), 1e-5) << "sem " << sem;
  }
}

// Generation standardises the front end's rows with the model's norm.audio.* (offline and
// streaming share normalize_audio_rows), and a model without audio normalisation reads them raw.
TEST(CasgAudioEncoder, RowsAreStandardisedWithTheModelsStatistics) {
  Tiny t;
  ASSERT_TRUE(t.m.config.normalize_audio);
  const int64_t F = t.m.config.mel_features();
  HostParams& p = t.m.params;
  for (int64_t k = 0; k < F; ++k) {
    p["norm.audio.mean"].data[size_t(k)] = 0.5f * float(k);
    p["norm.audio.std"].data[size_t(k)] = 2.0f;
  }
  Context cpu = Context::cpu();
  const AudioEncoderWeights w = pack_audio_encoder(cpu, p, t.m.config);
  std::vector<float> rows(size_t(2 * F));
  for (size_t i = 0; i < rows.size(); ++i) rows[i] = float(i);
  normalize_audio_rows(w, rows);
  for (int64_t r = 0; r < 2; ++r)
    for (int64_t k = 0; k < F; ++k)
      EXPECT_FLOAT_EQ(rows[size_t(r * F + k)], (float(r * F + k) - 0.5f * float(k)) / 2.0f);
  std::vector<float> ragged(size_t(F + 1));
  EXPECT_THROW(normalize_audio_rows(w, ragged), casg::Error);
  // The statistics reach generation; without normalisation the same weights see raw rows.
  const auto a = test::sine_audio(1.0, 16000, 3);
  const auto with = run_generate(Context::cpu(), t.m, {a}, false);
  CasgModel identity = t.m;
  std::fill(identity.params["norm.audio.mean"].data.begin(),
            identity.params["norm.audio.mean"].data.end(), 0.0f);
  std::fill(identity.params["norm.audio.std"].data.begin(),
            identity.params["norm.audio.std"].data.end(), 1.0f);
  CasgModel raw = t.m;
  raw.config.normalize_audio = false;
  const auto ident = run_generate(Context::cpu(), identity, {a}, false);
  const auto rawg = run_generate(Context::cpu(), raw, {a}, false);
  EXPECT_GT(rel_err(with[0].rows, ident[0].rows), 1e-4);
  EXPECT_LT(rel_err(rawg[0].rows, ident[0].rows), 1e-7);
}

// PCM in memory takes load_model_audio's steps: resampled to the model's rate by io::resample,
// length checked with the caller's name.
TEST(CasgPipeline, PrepareModelAudioResamplesAndNamesTheInput) {
  const ModelConfig c = preset_config("casg-small");
  io::Audio a{22050, test::sine_audio(1.0, 22050, 1)};
  const io::Audio got = prepare_model_audio(a, c, "pcm");
  const io::Audio want = io::resample(a, c.sample_rate);
  EXPECT_EQ(got.sample_rate, c.sample_rate);
  EXPECT_EQ(got.samples, want.samples);
  try {
    prepare_model_audio(io::Audio{16000, std::vector<float>(100, 0.1f)}, c, "pcm");
    ADD_FAILURE() << "a 100-sample clip was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("pcm: the audio is too short"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(prepare_model_audio(io::Audio{16000, {}}, c, "pcm"), Error);
}
