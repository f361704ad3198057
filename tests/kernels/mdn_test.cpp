// The mixture-density head (kernels/mdn.hpp) on both backends: the NLL against the formula in
// double and its gradient against central differences of it, random shapes with guard regions,
// finite values for extreme inputs; the samples on Vulkan equal the CPU's for the same keys and
// frames, the mixture's mean and variance at temperature 1, the likeliest mean at 0, and the
// keying rule (seeds, streams and frames change a draw; a batch draws what each item draws alone).
#include "kernels/mdn.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <tuple>
#include <vector>

#include "kernels/philox.hpp"
#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

using test::Guarded;

struct Shape3 {
  int64_t N, K, D;
};
std::string name_of(const Shape3& s, const Context& ctx) {
  return std::to_string(s.N) + "x" + std::to_string(s.K) + "x" + std::to_string(s.D) +
         (ctx.is_cpu() ? " cpu" : " vulkan");
}

// Head rows with logits, means and raw log-sigmas drawn from their own ranges.
std::vector<float> random_heads(const Shape3& s, uint32_t seed, float logit, float mean,
                                float raw_lo, float raw_hi) {
  const int64_t W = mdn_head_width(s.K, s.D);
  const auto logits = test::random_vector(size_t(s.N * s.K), seed, -logit, logit);
  const auto means = test::random_vector(size_t(s.N * s.K * s.D), seed + 1, -mean, mean);
  const auto raws = test::random_vector(size_t(s.N * s.K * s.D), seed + 2, raw_lo, raw_hi);
  std::vector<float> head(size_t(s.N * W));
  for (int64_t n = 0; n < s.N; ++n)
    for (int64_t j = 0; j < W; ++j) {
      const int64_t kd = s.K * s.D;
      head[size_t(n * W + j)] = j < s.K        ? logits[size_t(n * s.K + j)]
                                : j < s.K + kd ? means[size_t(n * kd + j - s.K)]
                                               : raws[size_t(n * kd + j - s.K - kd)];
    }
  return head;
}

// −log p of every row by the formula in double, from the maxima.
std::vector<double> nll_formula(const std::vector<double>& head, const std::vector<float>& x,
                                const Shape3& s, const MdnLimits& limits) {
  const int64_t W = mdn_head_width(s.K, s.D);
  std::vector<double> out(size_t(s.N));
  for (int64_t n = 0; n < s.N; ++n) {
    const double* h = head.data() + n * W;
    const double lmax = *std::max_element(h, h + s.K);
    double lsum = 0;
    for (int64_t k = 0; k < s.K; ++k) lsum += std::exp(h[k] - lmax);
    std::vector<double> a(size_t(s.K));
    for (int64_t k = 0; k < s.K; ++k) {
      a[size_t(k)] = h[k] - lmax - std::log(lsum);
      for (int64_t d = 0; d < s.D; ++d) {
        const double mu = h[s.K + k * s.D + d];
        const double ls = std::clamp(h[s.K + s.K * s.D + k * s.D + d], double(limits.log_sigma_min),
                                     double(limits.log_sigma_max));
        const double z = (x[size_t(n * s.D + d)] - mu) / std::exp(ls);
        a[size_t(k)] += -0.5 * z * z - ls - 0.5 * std::log(2 * M_PI);
      }
    }
    const double amax = *std::max_element(a.begin(), a.end());
    double asum = 0;
    for (double v : a) asum += std::exp(v - amax);
    out[size_t(n)] = -(amax + std::log(asum));
  }
  return out;
}

double mean_of(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return s / double(v.size());
}

// loss [1] and dhead already hold values: mdn_nll adds weight · mean −log p and its gradient,
// which central differences of the formula give; a raw log-sigma outside the limits keeps its
// value exactly (the clamp's gradient is 0 there).
TEST(Mdn, NllAndGradientMatchTheFormulaAndFiniteDifferences) {
  Context gpu = Context::vulkan(), cpu = Context::cpu();
  const MdnLimits limits{-0.5f, 0.6f};
  const float weight = 0.7f, loss_before = 0.25f;
  uint32_t seed = 11;
  for (Shape3 s :
       {Shape3{1, 1, 1}, {1, 1, 5}, {3, 2, 1}, {7, 3, 5}, {13, 5, 3}, {67, 4, 17}, {257, 2, 3}}) {
    const int64_t W = mdn_head_width(s.K, s.D);
    auto head = random_heads(s, seed, 2.0f, 1.5f, -0.8f, 0.8f);
    for (float& v : head)  // central differences need a step's room on either side of a limit
      for (float limit : {limits.log_sigma_min, limits.log_sigma_max})
        if (std::abs(v - limit) < 1e-3f) v = limit + 2e-3f;
    const auto target = test::random_vector(size_t(s.N * s.D), seed + 3, -1.5f, 1.5f);
    const auto before = test::random_vector(size_t(s.N * W), seed + 4, -0.1f, 0.1f);
    seed += 10;
    std::vector<double> x(head.begin(), head.end());
    const double want_loss = loss_before + weight * mean_of(nll_formula(x, target, s, limits));
    std::vector<float> want = test::central_differences(
        x, [&] { return weight * mean_of(nll_formula(x, target, s, limits)); });
    for (size_t i = 0; i < want.size(); ++i) want[i] += before[i];
    for (Context* ctx : {&gpu, &cpu}) {
      const std::string what = name_of(s, *ctx);
      Tensor loss = ctx->from({1}, std::vector<float>{loss_before});
      Guarded dhead(*ctx, {s.N, W}, before);
      mdn_nll(*ctx, ctx->from({s.N, W}, head), ctx->from({s.N, s.D}, target), s.K, limits, weight,
              loss, &dhead.tensor());
      const float got_loss = ctx->read(loss)[0];
      EXPECT_NEAR(got_loss, want_loss, (ctx->is_cpu() ? 1e-6 : 1e-5) * std::abs(want_loss)) << what;
      const auto got = dhead.read();
      test::expect_close(got, want, ctx->is_cpu() ? 1e-5 : 1e-4, what);
      for (int64_t n = 0; n < s.N; ++n)
        for (int64_t j = s.K + s.K * s.D; j < W; ++j) {
          const size_t i = size_t(n * W + j);
          if (head[i] < limits.log_sigma_min || head[i] > limits.log_sigma_max) {
            EXPECT_EQ(got[i], before[i]) << what << " element " << i;
          }
        }
    }
  }
}

// 16411 rows of K = 4: 65644 (row, component) pairs, one workgroup each, so the grid spills
// past 65535 into its second dimension; Vulkan against the CPU reference.
TEST(Mdn, NllOnAGridPastOneDimension) {
  Context gpu = Context::vulkan();
  const Shape3 s{16411, 4, 2};
  const int64_t W = mdn_head_width(s.K, s.D);
  const auto head = random_heads(s, 90, 1.5f, 1.0f, -1.0f, 1.0f);
  const auto target = test::random_vector(size_t(s.N * s.D), 91);
  const auto before = test::random_vector(size_t(s.N * W), 92);
  std::vector<float> want = before;
  const double want_loss =
      mdn_nll_cpu(head.data(), target.data(), s.N, s.K, s.D, {}, 1.0f / float(s.N), want.data());
  Tensor loss = gpu.zeros({1});
  Guarded dhead(gpu, {s.N, W}, before);
  mdn_nll(gpu, gpu.from({s.N, W}, head), gpu.from({s.N, s.D}, target), s.K, {}, 1.0f, loss,
          &dhead.tensor());
  EXPECT_NEAR(gpu.read(loss)[0], want_loss, 1e-5 * std::abs(want_loss));
  test::expect_close(dhead.read(), want, 1e-5, name_of(s, gpu));
}

// Without dhead only the loss moves; N = 0 adds nothing.
TEST(Mdn, NllWithoutGradientAndOnNoRows) {
  for (Context ctx : {Context::vulkan(), Context::cpu()}) {
    const Shape3 s{5, 3, 4};
    const int64_t W = mdn_head_width(s.K, s.D);
    const auto head = random_heads(s, 3, 1.0f, 1.0f, -1.0f, 1.0f);
    const auto target = test::random_vector(size_t(s.N * s.D), 4);
    Tensor loss = ctx.zeros({1});
    mdn_nll(ctx, ctx.from({s.N, W}, head), ctx.from({s.N, s.D}, target), s.K, {}, 1.0f, loss,
            nullptr);
    const std::vector<double> h(head.begin(), head.end());
    EXPECT_NEAR(ctx.read(loss)[0], mean_of(nll_formula(h, target, s, {})), 1e-4) << name_of(s, ctx);
    Tensor none = ctx.from({1}, std::vector<float>{3.0f});
    mdn_nll(ctx, ctx.zeros({0, W}), ctx.zeros({0, s.D}), s.K, {}, 1.0f, none, nullptr);
    EXPECT_EQ(ctx.read(none)[0], 3.0f);
  }
}

// Logits 1e4 apart (a naive softmax overflows), targets 1e3 from every mean at σ's floor (every
// component's density underflows), raw log-sigmas ±1e4 (clamped): the loss and the gradient
// stay finite, agree across backends and with the formula.
TEST(Mdn, NllIsFiniteForExtremeInputs) {
  const Shape3 s{6, 3, 4};
  const int64_t W = mdn_head_width(s.K, s.D);
  std::vector<float> head = random_heads(s, 21, 1.0f, 1.0f, -1.0f, 1.0f);
  std::vector<float> target = test::random_vector(size_t(s.N * s.D), 22);
  for (int64_t k = 0; k < s.K; ++k) {
    head[size_t(0 * W + k)] = k == 1 ? 1e4f : -1e4f;  // row 0: one logit dominates
    head[size_t(1 * W + k)] = 3e4f * float(k);        // row 1: huge and spread
    head[size_t(2 * W + k)] = -2e4f;                  // row 2: all equal, very negative
    for (int64_t d = 0; d < s.D; ++d) {
      head[size_t(3 * W + s.K + s.K * s.D + k * s.D + d)] = -1e4f;  // row 3: σ at the floor
      head[size_t(4 * W + s.K + s.K * s.D + k * s.D + d)] = 1e4f;   // row 4: σ at the ceiling
    }
  }
  for (int64_t d = 0; d < s.D; ++d) {
    target[size_t(3 * s.D + d)] = 1e3f;
    target[size_t(5 * s.D + d)] = -1e3f;
  }
  const std::vector<double> h(head.begin(), head.end());
  const double want = mean_of(nll_formula(h, target, s, {}));
  ASSERT_TRUE(std::isfinite(want));
  ASSERT_GT(want, 1e9);  // row 3 alone: ½ (1e3 e⁵)² · 4 / 6
  std::vector<float> grads[2];
  int which = 0;
  for (Context ctx : {Context::vulkan(), Context::cpu()}) {
    Tensor loss = ctx.zeros({1});
    Guarded dhead(ctx, {s.N, W});
    mdn_nll(ctx, ctx.from({s.N, W}, head), ctx.from({s.N, s.D}, target), s.K, {}, 1.0f, loss,
            &dhead.tensor());
    const float got = ctx.read(loss)[0];
    EXPECT_TRUE(std::isfinite(got)) << name_of(s, ctx);
    EXPECT_NEAR(got, want, 1e-5 * want) << name_of(s, ctx);
    grads[which] = dhead.read();
    EXPECT_FALSE(test::has_nan(grads[which++])) << name_of(s, ctx);
  }
  test::expect_close(grads[0], grads[1], 1e-5, "extreme inputs, vulkan against cpu");
}

std::vector<RngStream> streams(int64_t B, uint64_t seed, uint32_t first) {
  std::vector<RngStream> items;
  for (int64_t b = 0; b < B; ++b) items.push_back({seed, first + uint32_t(b) * 3u});
  return items;
}

// Several frames recorded before one submission; on Vulkan in guarded outputs. Equal to the
// CPU's within float rounding (the component choice is the same float arithmetic; σ ε differs
// by the device's exp and normals); at temperature 0 exactly the likeliest component's mean.
TEST(Mdn, SamplesOnVulkanEqualTheCpusForTheSameKeysAndFrames) {
  Context gpu = Context::vulkan(), cpu = Context::cpu();
  const MdnLimits limits{};
  uint32_t seed = 40;
  for (Shape3 s : {Shape3{1, 1, 1}, {1, 3, 2}, {5, 2, 7}, {13, 4, 5}, {67, 3, 9}, {130, 5, 4}})
    for (float temperature : {0.0f, 0.5f, 1.0f, 1.7f}) {
      const int64_t W = mdn_head_width(s.K, s.D);
      const auto head = random_heads(s, seed, 2.0f, 2.0f, -7.0f, 4.0f);
      const auto items = streams(s.N, 1000 + seed, seed * 5u);
      const auto key_rows = philox_key_rows(items);
      seed += 10;
      const std::vector<uint32_t> frames = {0, 1, 977};
      std::vector<Guarded> outs;
      outs.reserve(frames.size());
      Tensor h = gpu.from({s.N, W}, head), keys = philox_keys(gpu, items);
      for (uint32_t frame : frames) {
        outs.emplace_back(gpu, Shape{s.N, s.D});
        mdn_sample(gpu, h, keys, s.K, limits, frame, temperature, outs.back().tensor());
      }
      for (size_t f = 0; f < frames.size(); ++f) {
        const std::string what = name_of(s, gpu) + " T=" + std::to_string(temperature) + " frame " +
                                 std::to_string(frames[f]);
        std::vector<float> want(size_t(s.N * s.D));
        mdn_sample_cpu(head.data(), key_rows.data(), s.N, s.K, s.D, limits, frames[f], temperature,
                       want.data());
        const auto got = outs[f].read();
        test::expect_close(got, want, 1e-5, what);
        Tensor on_cpu = cpu.zeros({s.N, s.D});
        mdn_sample(cpu, cpu.from({s.N, W}, head), philox_keys(cpu, items), s.K, limits, frames[f],
                   temperature, on_cpu);
        EXPECT_EQ(cpu.read(on_cpu), want) << what;
        if (temperature != 0.0f) continue;
        for (int64_t n = 0; n < s.N; ++n) {
          const float* row = head.data() + n * W;
          const int64_t best = std::max_element(row, row + s.K) - row;
          for (int64_t d = 0; d < s.D; ++d)
            EXPECT_EQ(got[size_t(n * s.D + d)], row[s.K + best * s.D + d]) << what;
        }
      }
    }
}

// One head for B = 20000 items of distinct streams at temperature 1: per dim, the samples'
// mean within 5 standard errors (√(var / B)) of the mixture's Σ π μ, and their variance within
// 5 standard errors (√((m₄ − var²) / B), the mixture's fourth central moment m₄) of
// Σ π (σ² + μ²) − mean².
TEST(Mdn, SamplesAtTemperatureOneHaveTheMixturesMoments) {
  const int64_t B = 20000, K = 3, D = 2, W = mdn_head_width(K, D);
  const std::vector<float> logits = {0.3f, -0.5f, 1.0f},
                           means = {-2.0f, 1.0f, 0.5f, 3.0f, 1.5f, -1.0f};
  const std::vector<float> raws = {-1.0f, 0.0f, 0.4f, -0.3f, -2.0f, 0.2f};
  std::vector<float> one;
  for (const auto* part : {&logits, &means, &raws})
    one.insert(one.end(), part->begin(), part->end());
  std::vector<float> head;
  for (int64_t b = 0; b < B; ++b) head.insert(head.end(), one.begin(), one.end());
  std::vector<double> pi(K);
  double z = 0;
  for (int64_t k = 0; k < K; ++k) z += std::exp(double(logits[size_t(k)]));
  for (int64_t k = 0; k < K; ++k) pi[size_t(k)] = std::exp(double(logits[size_t(k)])) / z;
  for (Context ctx : {Context::vulkan(), Context::cpu()}) {
    Tensor out = ctx.zeros({B, D});
    mdn_sample(ctx, ctx.from({B, W}, head), philox_keys(ctx, streams(B, 77, 0)), K, {}, 4, 1.0f,
               out);
    const auto x = ctx.read(out);
    EXPECT_FALSE(test::has_nan(x));
    for (int64_t d = 0; d < D; ++d) {
      double mean = 0, second = 0, m4 = 0;
      for (int64_t k = 0; k < K; ++k) {
        const double mu = means[size_t(k * D + d)], sigma = std::exp(raws[size_t(k * D + d)]);
        mean += pi[size_t(k)] * mu;
        second += pi[size_t(k)] * (sigma * sigma + mu * mu);
      }
      const double var = second - mean * mean;
      for (int64_t k = 0; k < K; ++k) {
        const double c = means[size_t(k * D + d)] - mean,
                     s2 = std::exp(2 * raws[size_t(k * D + d)]);
        m4 += pi[size_t(k)] * (c * c * c * c + 6 * c * c * s2 + 3 * s2 * s2);
      }
      double got_mean = 0, got_sq = 0;
      for (int64_t b = 0; b < B; ++b) got_mean += x[size_t(b * D + d)];
      got_mean /= double(B);
      for (int64_t b = 0; b < B; ++b)
        got_sq += (x[size_t(b * D + d)] - got_mean) * (x[size_t(b * D + d)] - got_mean);
      const double got_var = got_sq / double(B - 1);
      const std::string what = (ctx.is_cpu() ? "cpu dim " : "vulkan dim ") + std::to_string(d);
      EXPECT_NEAR(got_mean, mean, 5 * std::sqrt(var / double(B))) << what;
      EXPECT_NEAR(got_var, var, 5 * std::sqrt((m4 - var * var) / double(B))) << what;
    }
  }
}

// The same key row and frame give the same draw, in a batch or alone; a different seed, stream
// or frame gives a different one.
TEST(Mdn, SeedsStreamsAndFramesKeyTheDraws) {
  const Shape3 s{1, 2, 6};
  const int64_t W = mdn_head_width(s.K, s.D);
  const auto head = random_heads(s, 60, 0.5f, 1.0f, -0.5f, 0.5f);
  for (Context ctx : {Context::vulkan(), Context::cpu()}) {
    const auto draw = [&](RngStream item, uint32_t frame) {
      Tensor out = ctx.zeros({1, s.D});
      mdn_sample(ctx, ctx.from({1, W}, head), philox_keys(ctx, {item}), s.K, {}, frame, 1.0f, out);
      return ctx.read(out);
    };
    const auto base = draw({5, 2}, 10);
    EXPECT_EQ(draw({5, 2}, 10), base);
    for (const auto& other : {draw({6, 2}, 10), draw({5, 3}, 10), draw({5, 2}, 11)})
      for (int64_t d = 0; d < s.D; ++d) EXPECT_NE(other[size_t(d)], base[size_t(d)]);
    // A batch of four streams, its rows in another order than their ids.
    const std::vector<RngStream> items = {{5, 9}, {5, 2}, {8, 2}, {5, 40}};
    std::vector<float> heads;
    for (size_t b = 0; b < items.size(); ++b) heads.insert(heads.end(), head.begin(), head.end());
    Tensor batch = ctx.zeros({int64_t(items.size()), s.D});
    mdn_sample(ctx, ctx.from({int64_t(items.size()), W}, heads), philox_keys(ctx, items), s.K, {},
               10, 1.0f, batch);
    const auto all = ctx.read(batch);
    for (size_t b = 0; b < items.size(); ++b)
      EXPECT_EQ(std::vector<float>(all.begin() + b * s.D, all.begin() + (b + 1) * s.D),
                draw(items[b], 10))
          << b << (ctx.is_cpu() ? " cpu" : " vulkan");
  }
}

TEST(Mdn, RejectsBadShapesAndSettings) {
  for (Context ctx : {Context::cpu(), Context::vulkan()}) {
    const int64_t K = 2, D = 3, N = 4, W = mdn_head_width(K, D);
    Tensor head = ctx.zeros({N, W}), target = ctx.zeros({N, D}), loss = ctx.zeros({1}),
           dhead = ctx.zeros({N, W}), keys = philox_keys(ctx, streams(N, 1, 0)),
           out = ctx.zeros({N, D});
    EXPECT_NO_THROW(mdn_nll(ctx, head, target, K, {}, 1.0f, loss, &dhead));
    EXPECT_NO_THROW(mdn_sample(ctx, head, keys, K, {}, 0, 1.0f, out));
    Tensor narrow = ctx.zeros({N, W - 1}), flat = ctx.zeros({N * D}), two = ctx.zeros({2}),
           short_dhead = ctx.zeros({N, W - 1}), short_keys = ctx.zeros({N, 3}),
           few_keys = philox_keys(ctx, streams(N - 1, 1, 0));
    EXPECT_THROW(mdn_nll(ctx, narrow, target, K, {}, 1.0f, loss, &dhead), Error);
    EXPECT_THROW(mdn_nll(ctx, head, flat, K, {}, 1.0f, loss, &dhead), Error);
    EXPECT_THROW(mdn_nll(ctx, head, target, 3, {}, 1.0f, loss, &dhead), Error);
    EXPECT_THROW(mdn_nll(ctx, head, target, 0, {}, 1.0f, loss, &dhead), Error);
    EXPECT_THROW(mdn_nll(ctx, head, target, K, {}, 1.0f, two, &dhead), Error);
    EXPECT_THROW(mdn_nll(ctx, head, target, K, {}, 1.0f, loss, &short_dhead), Error);
    EXPECT_THROW(mdn_nll(ctx, head, target, K, {1.0f, 0.0f}, 1.0f, loss, &dhead), Error);
    EXPECT_THROW(mdn_sample(ctx, narrow, keys, K, {}, 0, 1.0f, out), Error);
    EXPECT_THROW(mdn_sample(ctx, head, short_keys, K, {}, 0, 1.0f, out), Error);
    EXPECT_THROW(mdn_sample(ctx, head, few_keys, K, {}, 0, 1.0f, out), Error);
    EXPECT_THROW(mdn_sample(ctx, head, keys, K, {}, 0, -0.5f, out), Error);
    EXPECT_THROW(mdn_sample(ctx, head, keys, K, {}, 0, NAN, out), Error);
    EXPECT_THROW(mdn_sample(ctx, head, keys, K, {1.0f, 0.0f}, 0, 1.0f, out), Error);
    EXPECT_EQ(test::error_message([&] { mdn_sample(ctx, head, keys, K, {}, 0, -0.5f, out); }),
              "mdn_sample: temperature -0.500000 is not >= 0");
  }
}

}  // namespace
}  // namespace casg
