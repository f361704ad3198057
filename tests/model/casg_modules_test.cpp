// Each CASG module against a naive CPU loop, and Vulkan against the CPU backend.
#include <gtest/gtest.h>

#include <cmath>

#include "core/error.hpp"
#include "kernels/ar_feedback.hpp"
#include "model/pipeline.hpp"
#include "motion/features.hpp"
#include "motion/rotations.hpp"
#include "tests/model/casg_helpers.hpp"

using namespace casg;
using namespace casg::model;
using casg::test::randn;
using casg::test::run_generate;
using casg::test::Tiny;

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
  EXPECT_LT(test::relative_error(motion_out[1], motion_out[0]), 1e-5);
  EXPECT_LT(test::relative_error(xin_out[1], xin_out[0]), 1e-5);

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
    EXPECT_LT(test::relative_error(ctx.read(out), want), 1e-5);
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
  EXPECT_LT(test::relative_error(part, ref), 1e-6);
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
  EXPECT_LT(test::relative_error(zs[1], zs[0]), 1e-4);
  const int64_t S = t.m.config.style_dim;
  std::vector<float> a(zs[0].begin(), zs[0].begin() + S),
      b(zs[0].begin() + S, zs[0].begin() + 2 * S);
  EXPECT_GT(test::relative_error(a, b), 1e-3);
  for (int64_t s = 0; s < S; ++s)
    EXPECT_EQ(zs[0][2 * S + s], 0.0f);  // default style of an untrained model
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
  EXPECT_LT(test::relative_error(results[1], results[0]), 1e-4);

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
  EXPECT_GT(test::relative_error(with[0].rows, ident[0].rows), 1e-4);
  EXPECT_LT(test::relative_error(rawg[0].rows, ident[0].rows), 1e-7);
}
