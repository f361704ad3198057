#include "train/losses.hpp"

#include <cmath>
#include <functional>

#include "tests/kernels/harness.hpp"

namespace casg::train {
namespace {

using test::Guarded;

enum class Kind { mse, l1, cosine, kl, accel, velocity };

// The definitions in double. x = pred (or stats), t = target, w = per-feature weights.
double naive(Kind k, const std::vector<double>& x, const std::vector<double>& t,
             const std::vector<double>& w, const Shape& s, bool time_major, double scale) {
  const int64_t D = s.back(), n = int64_t(x.size());
  auto wt = [&](int64_t i) { return w.empty() ? 1.0 : w[i % D]; };
  double sum = 0;
  if (k == Kind::mse || k == Kind::l1) {
    for (int64_t i = 0; i < n; ++i) {
      const double d = x[i] - t[i];
      sum += wt(i) * (k == Kind::mse ? d * d : std::abs(d));
    }
    return scale * sum / n;
  }
  if (k == Kind::cosine) {
    const int64_t rows = n / D;
    for (int64_t r = 0; r < rows; ++r) {
      double pt = 0, pp = 0, tt = 0;
      for (int64_t i = 0; i < D; ++i) {
        pt += x[r * D + i] * t[r * D + i];
        pp += x[r * D + i] * x[r * D + i];
        tt += t[r * D + i] * t[r * D + i];
      }
      sum += 1 - pt / (std::sqrt(pp) * std::sqrt(tt));
    }
    return scale * sum / rows;
  }
  if (k == Kind::kl) {
    const int64_t B = s[0], S = s[1] / 2;
    for (int64_t b = 0; b < B; ++b)
      for (int64_t j = 0; j < S; ++j) {
        const double mu = x[b * 2 * S + j], lv = x[b * 2 * S + S + j];
        sum += 0.5 * (mu * mu + std::exp(lv) - 1 - lv);
      }
    return scale * sum / B;
  }
  const int64_t T = time_major ? s[0] : s[1];
  const int64_t inner = time_major ? s[1] * s[2] : s[2], outer = n / (T * inner);
  if (k == Kind::velocity) {
    for (int64_t o = 0; o < outer; ++o)
      for (int64_t tt = 0; tt + 1 < T; ++tt)
        for (int64_t c = 0; c < inner; ++c) {
          const int64_t i = (o * T + tt) * inner + c;
          sum += wt(i) * std::abs((x[i + inner] - x[i]) - (t[i + inner] - t[i]));
        }
    return scale * sum / (outer * (T - 1) * inner);
  }
  for (int64_t o = 0; o < outer; ++o)
    for (int64_t tt = 1; tt + 1 < T; ++tt)
      for (int64_t c = 0; c < inner; ++c) {
        const int64_t i = (o * T + tt) * inner + c;
        const double ap = x[i + inner] - 2 * x[i] + x[i - inner];
        const double at = t[i + inner] - 2 * t[i] + t[i - inner];
        sum += wt(i) * std::abs(ap - at);
      }
  return scale * sum / (outer * (T - 2) * inner);
}

void run_loss(Context& ctx, Kind k, const Tensor& x, const Tensor& t, bool time_major,
              Tensor& value, Tensor* grad, const LossOptions& o) {
  switch (k) {
    case Kind::mse:
      return mse_loss(ctx, x, t, value, grad, o);
    case Kind::l1:
      return l1_loss(ctx, x, t, value, grad, o);
    case Kind::cosine:
      return cosine_loss(ctx, x, t, value, grad, o);
    case Kind::kl:
      return kl_loss(ctx, x, value, grad, o);
    case Kind::accel:
      return accel_l1_loss(ctx, x, t, time_major, value, grad, o);
    case Kind::velocity:
      return velocity_l1_loss(ctx, x, t, time_major, value, grad, o);
  }
}

struct Case {
  Kind kind;
  const char* name;
  Shape shape;
  bool weighted, time_major;
};

const Case kSmall[] = {
    {Kind::mse, "mse", {3, 5}, true, false},
    {Kind::mse, "mse", {7}, false, false},
    {Kind::l1, "l1", {2, 3, 4}, true, false},
    {Kind::cosine, "cosine", {4, 6}, false, false},
    {Kind::kl, "kl", {3, 8}, false, false},
    {Kind::accel, "accel", {2, 5, 3}, true, false},
    {Kind::accel, "accel tm", {6, 2, 3}, false, true},
    {Kind::accel, "accel T3", {1, 3, 2}, false, false},
    {Kind::velocity, "velocity", {2, 5, 3}, true, false},
    {Kind::velocity, "velocity tm", {7, 2, 3}, false, true},
    {Kind::velocity, "velocity T2", {1, 2, 1}, false, false},
};

TEST(Losses, CpuMatchesDefinitionAndFiniteDifferences) {
  Context cpu = Context::cpu();
  uint32_t seed = 1;
  for (const Case& c : kSmall) {
    const int64_t n = shape_numel(c.shape), D = c.shape.back();
    auto xf = test::random_vector(n, seed++, -1.5f, 1.5f), tf = test::random_vector(n, seed++);
    auto wf = test::random_vector(D, seed++, 0.2f, 2.0f);
    std::vector<double> x(xf.begin(), xf.end()), t(tf.begin(), tf.end()), w;
    if (c.weighted) w.assign(wf.begin(), wf.end());
    const float scale = 1.7f;
    Tensor tx = cpu.from(c.shape, xf), tt = cpu.from(c.shape, tf), tw = cpu.from({D}, wf);
    Tensor value = cpu.zeros({1}), grad = cpu.zeros(c.shape);
    LossOptions o;
    o.scale = scale;
    o.weights = c.weighted ? &tw : nullptr;
    run_loss(cpu, c.kind, tx, tt, c.time_major, value, &grad, o);
    const double want = naive(c.kind, x, t, w, c.shape, c.time_major, scale);
    EXPECT_NEAR(cpu.read(value)[0], want, 1e-5 * std::max(1.0, std::abs(want))) << c.name;
    const std::vector<float> fd = test::central_differences(
        x, [&] { return naive(c.kind, x, t, w, c.shape, c.time_major, scale); });
    test::expect_close(cpu.read(grad), fd, 1e-4, std::string(c.name) + " grad vs fd");
  }
}

TEST(Losses, VulkanMatchesCpu) {
  Context cpu = Context::cpu(), gpu = Context::vulkan();
  const Case kLarge[] = {
      {Kind::mse, "mse", {64, 1140}, true, false},
      {Kind::mse, "mse big", {300, 1131}, false, false},
      {Kind::l1, "l1", {8, 33, 97}, true, false},
      {Kind::cosine, "cosine", {300, 77}, false, false},
      {Kind::kl, "kl", {32, 256}, false, false},
      {Kind::accel, "accel", {4, 64, 1140}, true, false},
      {Kind::accel, "accel tm", {40, 8, 75}, true, true},
      {Kind::velocity, "velocity", {3, 61, 1140}, true, false},
      {Kind::velocity, "velocity tm", {37, 5, 17 * 18}, true, true},
  };
  uint32_t seed = 100;
  for (const Case& c : kLarge)
    for (bool acc : {false, true}) {
      const int64_t n = shape_numel(c.shape), D = c.shape.back();
      auto x = test::random_vector(n, seed++, -1.5f, 1.5f), t = test::random_vector(n, seed++);
      auto w = test::random_vector(D, seed++, 0.2f, 2.0f), g0 = test::random_vector(n, seed++);
      std::vector<float> vals[2], grads[2];
      for (int b = 0; b < 2; ++b) {
        Context& ctx = b ? gpu : cpu;
        Tensor tx = ctx.from(c.shape, x), tt = ctx.from(c.shape, t), tw = ctx.from({D}, w);
        Tensor value = ctx.from({3}, std::vector<float>{0.25f, 0.5f, 0.75f});
        Guarded grad(ctx, c.shape, acc ? g0 : std::vector<float>(n, 0.0f));
        LossOptions o;
        o.scale = 0.8f;
        o.weights = c.weighted ? &tw : nullptr;
        o.accumulate = acc;
        o.value_index = 1;
        o.accumulate_value = acc;
        run_loss(ctx, c.kind, tx, tt, c.time_major, value, &grad.tensor(), o);
        vals[b] = ctx.read(value);
        grads[b] = grad.read();
      }
      const std::string what = std::string(c.name) + (acc ? " accumulate" : "");
      test::expect_close(vals[1], vals[0], 1e-5, what + " value");
      EXPECT_EQ(vals[1][0], 0.25f) << what;
      EXPECT_EQ(vals[1][2], 0.75f) << what;
      test::expect_close(grads[1], grads[0], 1e-5, what + " grad");
    }
}

TEST(Losses, ValueOnlyAndShapeChecks) {
  Context gpu = Context::vulkan();
  Tensor a = gpu.from({2, 3}, test::random_vector(6, 1)),
         b = gpu.from({2, 3}, test::random_vector(6, 2));
  Tensor v = gpu.zeros({1}), bad = gpu.zeros({3, 2}), w4 = gpu.zeros({4});
  mse_loss(gpu, a, b, v, nullptr);
  EXPECT_GT(gpu.read(v)[0], 0.0f);
  EXPECT_THROW(mse_loss(gpu, a, bad, v, nullptr), Error);
  EXPECT_THROW(l1_loss(gpu, a, b, v, &bad), Error);
  LossOptions o;
  o.weights = &w4;
  EXPECT_THROW(mse_loss(gpu, a, b, v, nullptr, o), Error);
  EXPECT_THROW(accel_l1_loss(gpu, a.reshaped({1, 2, 3}), b.reshaped({1, 2, 3}), false, v, nullptr),
               Error);
  EXPECT_THROW(
      velocity_l1_loss(gpu, a.reshaped({1, 1, 6}), b.reshaped({1, 1, 6}), false, v, nullptr),
      Error);
  EXPECT_THROW(kl_loss(gpu, gpu.zeros({2, 3}), v, nullptr), Error);
}

TEST(Losses, FeatureWeightsFollowGroups) {
  const motion::FeatureLayout L = motion::FeatureLayout::prediction(2);
  GroupWeights g{2.0f, 3.0f, 4.0f, 5.0f};
  auto w = feature_weights(L, g);
  ASSERT_EQ(int(w.size()), L.dims);
  EXPECT_EQ(w[L.root_position], 2.0f);
  EXPECT_EQ(w[L.root_rotation + 5], 3.0f);
  EXPECT_EQ(w[L.root_velocity], 4.0f);
  EXPECT_EQ(w[L.root_angular_velocity + 2], 5.0f);
  EXPECT_EQ(w[L.position(1) + 2], 2.0f);
  EXPECT_EQ(w[L.rotation(1)], 3.0f);
  EXPECT_EQ(w[L.velocity(0)], 4.0f);
  EXPECT_EQ(w[L.angular_velocity(1) + 2], 5.0f);
  auto w2 = feature_weights(L, {{"positions", 0.5f}}, 0.0f);
  EXPECT_EQ(w2[L.position(0)], 0.5f);
  EXPECT_EQ(w2[L.rotation(0)], 0.0f);
}

}  // namespace
}  // namespace casg::train
