#include "train/optimizer.hpp"

#include <cmath>
#include <filesystem>

#include "kernels/activation.hpp"
#include "kernels/linear.hpp"
#include "kernels/transpose.hpp"
#include "model/hf_config.hpp"
#include "tests/kernels/harness.hpp"
#include "train/losses.hpp"

namespace casg::train {
namespace {

// Adam / AdamW written out from the paper / PyTorch docs, in double.
void reference_adam(std::vector<double>& w, const std::vector<std::vector<double>>& grads,
                    const AdamConfig& c) {
  std::vector<double> m(w.size(), 0.0), v(w.size(), 0.0);
  for (size_t t = 1; t <= grads.size(); ++t) {
    const double lr = c.lr * std::pow(double(c.lr_gamma), double((t - 1) / c.decay_every));
    for (size_t i = 0; i < w.size(); ++i) {
      double g = grads[t - 1][i];
      if (c.decoupled)
        w[i] -= lr * c.weight_decay * w[i];
      else
        g += c.weight_decay * w[i];
      m[i] = c.beta1 * m[i] + (1 - c.beta1) * g;
      v[i] = c.beta2 * v[i] + (1 - c.beta2) * g * g;
      const double mh = m[i] / (1 - std::pow(double(c.beta1), double(t)));
      const double vh = v[i] / (1 - std::pow(double(c.beta2), double(t)));
      w[i] -= lr * mh / (std::sqrt(vh) + c.eps);
    }
  }
}

// One parameter tensor from w0 through one Adam step per gradient, on one backend: the
// parameters after each step, and the optimizer's step count.
struct AdamRun {
  std::vector<std::vector<float>> after;
  int64_t steps = 0;
};
AdamRun run_adam(bool vulkan, const AdamConfig& cfg, const std::vector<float>& w0,
                 const std::vector<std::vector<float>>& grads) {
  Context ctx = vulkan ? Context::vulkan() : Context::cpu();
  const int64_t n = int64_t(w0.size());
  Tensor p = ctx.from({n}, w0), g = ctx.zeros({n});
  ParamSet ps;
  ps.add(ctx, "w", p, g);
  Adam opt(cfg);
  AdamRun r;
  for (const std::vector<float>& grad : grads) {
    ctx.write(g, grad.data());
    opt.step(ctx, ps);
    r.after.push_back(ctx.read(p));
  }
  r.steps = opt.step_count();
  return r;
}

TEST(Adam, MatchesReferenceOnBothBackends) {
  for (bool decoupled : {false, true}) {
    AdamConfig cfg;
    cfg.lr = 0.05f;
    cfg.weight_decay = 0.1f;
    cfg.decoupled = decoupled;
    cfg.lr_gamma = 0.9f;
    cfg.decay_every = 2;
    const int64_t n = 1000, steps = 6;
    auto w0 = test::random_vector(n, 1);
    std::vector<std::vector<float>> gs;
    std::vector<std::vector<double>> gd;
    for (int s = 0; s < steps; ++s) {
      gs.push_back(test::random_vector(n, 10 + s, -2, 2));
      gd.emplace_back(gs.back().begin(), gs.back().end());
    }
    std::vector<double> want(w0.begin(), w0.end());
    reference_adam(want, gd, cfg);
    for (bool vulkan : {false, true}) {
      const AdamRun r = run_adam(vulkan, cfg, w0, gs);
      const std::string what =
          std::string(decoupled ? "adamw" : "adam") + (vulkan ? " vulkan" : " cpu");
      test::expect_close(r.after.back(), std::vector<float>(want.begin(), want.end()), 1e-5, what);
      EXPECT_EQ(r.steps, steps);
    }
  }
}

// RAdam against ZeroEGGS' own (ZEGGS/optimizers.py, tools/make_zeggs_fixtures.py): the momentum
// steps while ρ_t < 5, then the rectified adaptive ones, every step's parameters.
TEST(Adam, RectifiedMatchesZeroEggsRadamOnBothBackends) {
  const auto j =
      model::read_json_file(std::filesystem::path(CASG_TEST_DATA) / "train/radam_zeggs.json");
  AdamConfig cfg;
  cfg.rectified = true;
  cfg.lr = j.at("lr").get<float>();
  cfg.eps = j.at("eps").get<float>();
  const auto w0 = j.at("param").get<std::vector<float>>();
  const auto grads = j.at("grads").get<std::vector<std::vector<float>>>();
  const auto after = j.at("after").get<std::vector<std::vector<float>>>();
  EXPECT_TRUE(adam_step(cfg, cfg.lr, 5).momentum_only);
  EXPECT_FALSE(adam_step(cfg, cfg.lr, 6).momentum_only);
  for (bool vulkan : {false, true}) {
    const AdamRun r = run_adam(vulkan, cfg, w0, grads);
    for (size_t s = 0; s < grads.size(); ++s)
      test::expect_close(r.after[s], after[s], 1e-6,
                         std::string(vulkan ? "vulkan" : "cpu") + " step " + std::to_string(s + 1));
  }
}

TEST(Adam, LearningRateDecay) {
  AdamConfig cfg;
  cfg.lr = 1e-3f;
  cfg.lr_gamma = 0.995f;
  cfg.decay_every = 100;
  Adam opt(cfg);
  EXPECT_FLOAT_EQ(opt.learning_rate(0), 1e-3f);
  EXPECT_FLOAT_EQ(opt.learning_rate(99), 1e-3f);
  EXPECT_FLOAT_EQ(opt.learning_rate(100), 1e-3f * 0.995f);
  EXPECT_NEAR(opt.learning_rate(1000), 1e-3 * std::pow(0.995, 10), 1e-10);
}

TEST(Adam, GlobalNormClipping) {
  for (bool vulkan : {false, true}) {
    Context ctx = vulkan ? Context::vulkan() : Context::cpu();
    auto a = test::random_vector(300, 1, -2, 2), b = test::random_vector(70000, 2, -2, 2);
    double norm2 = 0;
    for (float v : a) norm2 += double(v) * v;
    for (float v : b) norm2 += double(v) * v;
    for (float max_norm : {1.0f, 1e6f}) {
      ParamSet ps;
      Tensor ga = ctx.from({300}, a), gb = ctx.from({70000}, b);
      ps.add(ctx, "a", ctx.zeros({300}), ga);
      ps.add(ctx, "b", ctx.zeros({70000}), gb);
      Tensor n2 = ps.grad_norm_squared(ctx);
      Tensor clip = ps.clip_grad_norm(ctx, max_norm);
      const auto c = ctx.read(clip);
      EXPECT_NEAR(ctx.read(n2)[0], norm2, 1e-5 * norm2);
      EXPECT_NEAR(c[1], norm2, 1e-5 * norm2);
      const double coef = std::min(1.0, max_norm / (std::sqrt(norm2) + 1e-6));
      EXPECT_NEAR(c[0], coef, 1e-5 * coef);
      std::vector<float> wa(a.size()), wb(b.size());
      for (size_t i = 0; i < a.size(); ++i) wa[i] = float(a[i] * coef);
      for (size_t i = 0; i < b.size(); ++i) wb[i] = float(b[i] * coef);
      test::expect_close(ctx.read(ga), wa, 1e-5, "clipped a");
      test::expect_close(ctx.read(gb), wb, 1e-5, "clipped b");
      ps.zero_grads(ctx);
      for (float v : ctx.read(gb)) ASSERT_EQ(v, 0.0f);
    }
  }
}

TEST(Adam, StateRoundTrip) {
  Context gpu = Context::vulkan();
  Tensor p = gpu.from({5}, test::random_vector(5, 1)), g = gpu.from({5}, test::random_vector(5, 2));
  ParamSet ps;
  ps.add(gpu, "p", p, g);
  Adam opt;
  opt.step(gpu, ps);
  opt.step(gpu, ps);
  auto st = opt.state(gpu, ps);
  ASSERT_EQ(st.count("p.m"), 1u);
  ASSERT_EQ(st.at("step")[0], 2.0f);
  Tensor p2 = gpu.from({5}, gpu.read(p)), g2 = gpu.from({5}, gpu.read(g));
  ParamSet ps2;
  ps2.add(gpu, "p", p2, g2);
  Adam opt2;
  opt2.load_state(gpu, ps2, st);
  EXPECT_EQ(opt2.step_count(), 2);
  opt.step(gpu, ps);
  opt2.step(gpu, ps2);
  EXPECT_EQ(gpu.read(p), gpu.read(p2));
  st.erase("p.v");
  EXPECT_THROW(opt2.load_state(gpu, ps2, st), Error);
}

// A 2-layer MLP (8 -> 32 tanh -> 4) regressing a fixed nonlinear target, 50 Adam steps.
std::vector<float> train_mlp(Context& ctx) {
  const int64_t N = 64, In = 8, Hd = 32, Out = 4;
  auto x = test::random_vector(N * In, 1);
  std::vector<float> y(N * Out);
  for (int64_t i = 0; i < N; ++i)
    for (int64_t o = 0; o < Out; ++o)
      y[i * Out + o] = std::sin(2 * x[i * In + o]) * x[i * In + o + 4];
  auto w1 = test::random_vector(Hd * In, 2, -0.35f, 0.35f),
       b1 = test::random_vector(Hd, 3, -0.1f, 0.1f);
  auto w2 = test::random_vector(Out * Hd, 4, -0.18f, 0.18f),
       b2 = test::random_vector(Out, 5, -0.1f, 0.1f);
  LinearWeights l1 = pack_linear(ctx, w1.data(), b1.data(), Hd, In);
  LinearWeights l2 = pack_linear(ctx, w2.data(), b2.data(), Out, Hd);
  Tensor tx = ctx.from({N, In}, x), ty = ctx.from({N, Out}, y);
  Tensor pre = ctx.zeros({N, Hd}), h = ctx.zeros({N, Hd}), pred = ctx.zeros({N, Out});
  Tensor dpred = ctx.zeros({N, Out}), dh = ctx.zeros({N, Hd}), dpre = ctx.zeros({N, Hd});
  Tensor gw1 = ctx.zeros({In, Hd}), gb1 = ctx.zeros({Hd}), gw2 = ctx.zeros({Hd, Out}),
         gb2 = ctx.zeros({Out});
  ParamSet ps;  // the GEMM-layout weights w_t are trained; w is refreshed by a transpose
  ps.add(ctx, "l1.w_t", l1.w_t, gw1);
  ps.add(ctx, "l1.b", l1.bias, gb1);
  ps.add(ctx, "l2.w_t", l2.w_t, gw2);
  ps.add(ctx, "l2.b", l2.bias, gb2);
  AdamConfig cfg;
  cfg.lr = 0.01f;
  cfg.clip_norm = 5.0f;
  cfg.decoupled = true;
  cfg.weight_decay = 1e-4f;
  Adam opt(cfg);
  Tensor losses = ctx.zeros({50});
  for (int step = 0; step < 50; ++step) {
    ps.zero_grads(ctx);
    linear_forward(ctx, tx, l1, pre);
    activation_forward(ctx, pre, h, Activation::tanh);
    linear_forward(ctx, h, l2, pred);
    LossOptions o;
    o.value_index = step;
    mse_loss(ctx, pred, ty, losses, &dpred, o);
    linear_backward(ctx, dpred, h, l2, &dh, &gw2, &gb2);
    activation_backward(ctx, pre, dh, dpre, Activation::tanh);
    linear_backward(ctx, dpre, tx, l1, nullptr, &gw1, &gb1);
    opt.step(ctx, ps);
    transpose(ctx, l1.w_t, l1.w);
    transpose(ctx, l2.w_t, l2.w);
    ctx.run();  // one submission per step
  }
  return ctx.read(losses);
}

TEST(Training, MlpLossCurveIsReproducibleAndFalls) {
  std::vector<float> curves[2];
  for (int b = 0; b < 2; ++b) {
    Context ctx = b ? Context::vulkan() : Context::cpu();
    const auto first = train_mlp(ctx);
    const auto second = train_mlp(ctx);
    EXPECT_EQ(first, second) << (b ? "vulkan" : "cpu") << ": not bitwise reproducible";
    EXPECT_FALSE(test::has_nan(first));
    EXPECT_LT(first.back(), 0.5f * first.front())
        << (b ? "vulkan" : "cpu") << ": loss did not fall";
    curves[b] = first;
  }
  test::expect_close(curves[1], curves[0], 1e-3, "vulkan vs cpu loss curve");
}

}  // namespace
}  // namespace casg::train
