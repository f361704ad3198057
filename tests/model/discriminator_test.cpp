// The adversarial term's discriminator (model/discriminator.hpp): its backward against central
// differences of its forward on the CPU backend (the motion's gradient and every weight's), and
// the Vulkan backend's forward and backward equal to the CPU's, on windows from one score to
// several, primes among them, with guard regions around the outputs.
#include "model/discriminator.hpp"

#include <gtest/gtest.h>

#include <functional>
#include <string>

#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

using test::Guarded;

// Three hidden layers of an odd width over 3 motion and 2 audio channels: patches of 15 frames.
model::DiscriminatorShape small_shape() {
  model::DiscriminatorShape s;
  s.motion = 3;
  s.audio = 2;
  s.channels = 5;
  s.kernel = 3;
  s.layers = 3;
  return s;
}

struct Case {
  int64_t B, T;
};
const Case kCases[] = {{1, 15}, {2, 17}, {3, 31}};  // one score, primes

// L = Σ c · scores for fixed random c, on the given context, and the sign of every hidden
// pre-activation (which side of the leaky ReLU's kink it is on).
struct Probe {
  Context& ctx;
  model::DiscriminatorWeights w;
  std::vector<float> motion, audio, c;
  int64_t B, T, To;

  double loss(std::vector<bool>& signs) {
    const model::DiscriminatorShape& s = w.shape;
    Tensor scores = ctx.zeros({B, 1, To});
    model::DiscriminatorActivations act;
    model::discriminator_forward(ctx, w, ctx.from({B, s.motion, T}, motion),
                                 ctx.from({B, s.audio, T}, audio), scores, &act);
    signs.clear();
    for (const Tensor& pre : act.pre)
      for (float x : ctx.read(pre)) signs.push_back(x > 0);
    const std::vector<float> v = ctx.read(scores);
    double l = 0;
    for (size_t i = 0; i < v.size(); ++i) l += double(c[i]) * v[i];
    return l;
  }
};

TEST(Discriminator, ScoresOnePatchPerFrameItCanSeeWhole) {
  const model::DiscriminatorShape s = small_shape();
  EXPECT_EQ(s.receptive_field(), 15);
  EXPECT_EQ(s.scores(15), 1);
  EXPECT_EQ(s.scores(64), 50);
  EXPECT_NE(test::error_message([&] { s.scores(14); }).find("shorter than its patch"),
            std::string::npos);
  const model::HostParams p = model::init_discriminator(s, 7);
  EXPECT_EQ(p.size(), 8u);  // three hidden convs and the score's, weight and bias each
  EXPECT_EQ(p.at("discriminator.conv0.weight").shape, (std::vector<int64_t>{5, 5, 3}));
  EXPECT_EQ(p.at("discriminator.conv3.weight").shape, (std::vector<int64_t>{1, 5, 1}));
  EXPECT_EQ(p.at("discriminator.conv0.weight").data,
            model::init_discriminator(s, 7).at("discriminator.conv0.weight").data);
  EXPECT_NE(p.at("discriminator.conv0.weight").data,
            model::init_discriminator(s, 8).at("discriminator.conv0.weight").data);
}

TEST(Discriminator, BackwardMatchesFiniteDifferences) {
  Context ctx = Context::cpu();
  const model::DiscriminatorShape s = small_shape();
  uint32_t seed = 1;
  for (const Case& k : kCases) {
    const std::string what = std::to_string(k.B) + "x" + std::to_string(k.T);
    Probe p{ctx,
            model::pack_discriminator(ctx, model::init_discriminator(s, seed++), s),
            test::random_vector(size_t(k.B * s.motion * k.T), seed++, -2.0f, 2.0f),
            test::random_vector(size_t(k.B * s.audio * k.T), seed++, -2.0f, 2.0f),
            test::random_vector(size_t(k.B * s.scores(k.T)), seed++),
            k.B,
            k.T,
            s.scores(k.T)};
    // The analytic gradients, added onto weight gradients that already hold values.
    model::DiscriminatorActivations act;
    Tensor scores = ctx.zeros({k.B, 1, p.To}), dmotion = ctx.zeros({k.B, s.motion, k.T});
    model::discriminator_forward(ctx, p.w, ctx.from({k.B, s.motion, k.T}, p.motion),
                                 ctx.from({k.B, s.audio, k.T}, p.audio), scores, &act);
    std::vector<std::vector<float>> before;
    for (size_t l = 0; l < p.w.w.size(); ++l)
      for (bool weight : {true, false}) {
        const Tensor& t = weight ? p.w.w[l] : p.w.b[l];
        before.push_back(test::random_vector(size_t(t.numel()), seed++));
        (weight ? p.w.grad.w[l] : p.w.grad.b[l]) = ctx.from(t.shape(), before.back());
      }
    model::discriminator_backward(ctx, p.w, act, ctx.from({k.B, 1, p.To}, p.c), true, &dmotion);
    // Steps of 1e-3 in float32 keep the loss's rounding far below the gradients' size; an entry
    // whose step moves a pre-activation across the leaky ReLU's kink has no derivative to compare
    // (the differences average the two slopes) and takes the analytic value, at most a third of
    // them.
    int64_t entries = 0, across = 0;
    const auto fd = [&](std::vector<float>& x, const std::function<void()>& sync,
                        const std::vector<float>& analytic) {
      std::vector<float> g(x.size());
      std::vector<bool> sp, sm;
      for (size_t i = 0; i < x.size(); ++i) {
        const float keep = x[i], h = 1e-3f;
        x[i] = keep + h;
        sync();
        const double lp = p.loss(sp);
        x[i] = keep - h;
        sync();
        const double lm = p.loss(sm);
        x[i] = keep;
        sync();
        ++entries;
        const bool kink = sp != sm;
        across += kink ? 1 : 0;
        g[i] = kink ? analytic[i] : float((lp - lm) / (2.0 * double(h)));
      }
      return g;
    };
    const std::vector<float> got_motion = ctx.read(dmotion);
    EXPECT_FALSE(test::has_nan(got_motion)) << what;
    EXPECT_LE(test::relative_error(got_motion, fd(
                                                   p.motion, [] {}, got_motion)),
              5e-3)
        << what << " motion";
    size_t bi = 0;
    for (size_t l = 0; l < p.w.w.size(); ++l)
      for (bool weight : {true, false}) {
        Tensor& t = weight ? p.w.w[l] : p.w.b[l];
        const Tensor& g = weight ? p.w.grad.w[l] : p.w.grad.b[l];
        std::vector<float> host = ctx.read(t), got = ctx.read(g);
        for (size_t i = 0; i < got.size(); ++i) got[i] -= before[bi][i];
        ++bi;
        const std::vector<float> want = fd(
            host, [&] { ctx.write(t, host.data()); }, got);
        EXPECT_FALSE(test::has_nan(got)) << what;
        EXPECT_LE(test::relative_error(got, want), 5e-3)
            << what << " conv" << l << (weight ? ".weight" : ".bias");
      }
    EXPECT_LE(across * 3, entries)
        << what << ": " << across << " of " << entries << " steps cross a kink";
  }
}

TEST(Discriminator, VulkanEqualsCpu) {
  Context gpu = Context::vulkan(), cpu = Context::cpu();
  const model::DiscriminatorShape s = small_shape();
  uint32_t seed = 100;
  for (const Case& k : kCases) {
    const model::HostParams hp = model::init_discriminator(s, seed++);
    const auto motion = test::random_vector(size_t(k.B * s.motion * k.T), seed++, -2.0f, 2.0f);
    const auto audio = test::random_vector(size_t(k.B * s.audio * k.T), seed++, -2.0f, 2.0f);
    const int64_t To = s.scores(k.T);
    const auto dscores = test::random_vector(size_t(k.B * To), seed++);
    std::vector<std::vector<float>> want;  // the CPU's: scores, dmotion, then each gradient
    for (Context* ctx : {&cpu, &gpu}) {
      const std::string what = std::to_string(k.B) + "x" + std::to_string(k.T);
      model::DiscriminatorWeights w = model::pack_discriminator(*ctx, hp, s);
      for (size_t l = 0; l < w.w.size(); ++l) {
        w.grad.w[l] = ctx->zeros(w.w[l].shape());
        w.grad.b[l] = ctx->zeros(w.b[l].shape());
      }
      const Tensor m = ctx->from({k.B, s.motion, k.T}, motion),
                   a = ctx->from({k.B, s.audio, k.T}, audio);
      Guarded fused(*ctx, {k.B, 1, To}), kept(*ctx, {k.B, 1, To}),
          dmotion(*ctx, {k.B, s.motion, k.T});
      model::DiscriminatorActivations act;
      model::discriminator_forward(*ctx, w, m, a, fused.tensor());
      model::discriminator_forward(*ctx, w, m, a, kept.tensor(), &act);
      model::discriminator_backward(*ctx, w, act, ctx->from({k.B, 1, To}, dscores), true,
                                    &dmotion.tensor());
      std::vector<std::vector<float>> got{fused.read(), kept.read(), dmotion.read()};
      for (size_t l = 0; l < w.w.size(); ++l) {
        got.push_back(ctx->read(w.grad.w[l]));
        got.push_back(ctx->read(w.grad.b[l]));
      }
      test::expect_close(got[0], got[1], 1e-6, what + " fused and kept forward");
      if (ctx->is_cpu()) {
        want = got;
        continue;
      }
      for (size_t i = 0; i < got.size(); ++i)
        test::expect_close(got[i], want[i], 1e-5, what + " output " + std::to_string(i));
    }
  }
}

TEST(Discriminator, RejectsShapesThatDoNotMatch) {
  Context ctx = Context::cpu();
  const model::DiscriminatorShape s = small_shape();
  const model::DiscriminatorWeights w =
      model::pack_discriminator(ctx, model::init_discriminator(s, 1), s);
  Tensor m = ctx.zeros({2, 3, 20}), a = ctx.zeros({2, 2, 20}), sc = ctx.zeros({2, 1, 6});
  EXPECT_NO_THROW(model::discriminator_forward(ctx, w, m, a, sc));
  Tensor wide = ctx.zeros({2, 4, 20}), short_audio = ctx.zeros({2, 2, 19}),
         bad_scores = ctx.zeros({2, 1, 7}), too_short = ctx.zeros({2, 3, 14});
  EXPECT_THROW(model::discriminator_forward(ctx, w, wide, a, sc), Error);
  EXPECT_THROW(model::discriminator_forward(ctx, w, m, short_audio, sc), Error);
  EXPECT_THROW(model::discriminator_forward(ctx, w, m, a, bad_scores), Error);
  EXPECT_THROW(model::discriminator_forward(ctx, w, too_short, ctx.zeros({2, 2, 14}), sc), Error);
}

}  // namespace
}  // namespace casg
