// Softmax cross-entropy (kernels/softmax_xent.hpp) on both backends: the loss against the
// formula in double, the gradient against the formula (softmax − onehot) in double and against
// central differences of the loss, random shapes with guard regions; finite values for extreme
// logits; a grid past 65535 rows; the same bits on every run; bad targets refused on the CPU and
// on Vulkan a NaN loss with the row's gradient untouched.
#include "kernels/softmax_xent.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

using test::Guarded;

struct Shape2 {
  int64_t N, C;
};
std::string name_of(const Shape2& s, const Context& ctx) {
  return std::to_string(s.N) + "x" + std::to_string(s.C) + (ctx.is_cpu() ? " cpu" : " vulkan");
}

std::vector<float> random_targets(int64_t N, int64_t C, uint32_t seed) {
  auto u = test::random_vector(size_t(N), seed, 0.0f, 1.0f);
  for (float& t : u) t = std::min(float(C - 1), std::floor(t * float(C)));
  return u;
}

// Every row's −log softmax[t] in double, from the row's maximum.
std::vector<double> xent_formula(const std::vector<double>& l, const std::vector<float>& t,
                                 const Shape2& s) {
  std::vector<double> out(size_t(s.N));
  for (int64_t n = 0; n < s.N; ++n) {
    const double* row = l.data() + n * s.C;
    const double m = *std::max_element(row, row + s.C);
    double z = 0;
    for (int64_t c = 0; c < s.C; ++c) z += std::exp(row[c] - m);
    out[size_t(n)] = m + std::log(z) - row[int64_t(t[size_t(n)])];
  }
  return out;
}

double mean_of(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return s / double(v.size());
}

// scale · (softmax − onehot) in double.
std::vector<float> gradient_formula(const std::vector<float>& l, const std::vector<float>& t,
                                    const Shape2& s, double scale) {
  std::vector<float> g(l.size());
  for (int64_t n = 0; n < s.N; ++n) {
    const float* row = l.data() + n * s.C;
    const double m = *std::max_element(row, row + s.C);
    double z = 0;
    for (int64_t c = 0; c < s.C; ++c) z += std::exp(row[c] - m);
    for (int64_t c = 0; c < s.C; ++c)
      g[size_t(n * s.C + c)] =
          float(scale * (std::exp(row[c] - m) / z - (c == int64_t(t[size_t(n)]) ? 1.0 : 0.0)));
  }
  return g;
}

// loss [3] and dlogits already hold values: softmax_xent adds weight · mean to loss[1] only,
// and its gradient, which the formula and central differences give, to dlogits.
TEST(SoftmaxXent, LossAndGradientMatchTheFormulaAndFiniteDifferences) {
  Context gpu = Context::vulkan(), cpu = Context::cpu();
  const float weight = 0.7f;
  const std::vector<float> loss_before = {0.5f, 0.25f, -2.0f};
  uint32_t seed = 11;
  for (Shape2 s :
       {Shape2{1, 1}, {1, 2}, {3, 5}, {7, 13}, {13, 67}, {67, 31}, {5, 257}, {2, 1031}}) {
    const auto logits = test::random_vector(size_t(s.N * s.C), seed, -3.0f, 3.0f);
    const auto targets = random_targets(s.N, s.C, seed + 1);
    const auto before = test::random_vector(size_t(s.N * s.C), seed + 2, -0.1f, 0.1f);
    seed += 10;
    std::vector<double> x(logits.begin(), logits.end());
    const double want_loss = loss_before[1] + weight * mean_of(xent_formula(x, targets, s));
    std::vector<float> fd =
        test::central_differences(x, [&] { return weight * mean_of(xent_formula(x, targets, s)); });
    std::vector<float> exact = gradient_formula(logits, targets, s, weight / double(s.N));
    for (size_t i = 0; i < fd.size(); ++i) fd[i] += before[i], exact[i] += before[i];
    for (Context* ctx : {&gpu, &cpu}) {
      const std::string what = name_of(s, *ctx);
      Tensor loss = ctx->from({3}, loss_before);
      Guarded dlogits(*ctx, {s.N, s.C}, before);
      softmax_xent(*ctx, ctx->from({s.N, s.C}, logits), ctx->from({s.N}, targets), weight, loss, 1,
                   &dlogits.tensor());
      const auto got_loss = ctx->read(loss);
      EXPECT_EQ(got_loss[0], loss_before[0]) << what;
      EXPECT_EQ(got_loss[2], loss_before[2]) << what;
      EXPECT_NEAR(got_loss[1], want_loss, 1e-5 * std::max(1.0, std::abs(want_loss))) << what;
      const auto got = dlogits.read();
      test::expect_close(got, exact, ctx->is_cpu() ? 1e-6 : 1e-5, what + " against the formula");
      test::expect_close(got, fd, 1e-4, what + " against central differences");
    }
  }
}

// 70001 rows: a grid past 65535 workgroups in one dimension, Vulkan against the reference;
// twice, with the same bits.
TEST(SoftmaxXent, OnAGridPastOneDimensionWithTheSameBitsEachRun) {
  Context gpu = Context::vulkan();
  const Shape2 s{70001, 3};
  const auto logits = test::random_vector(size_t(s.N * s.C), 90, -2.0f, 2.0f);
  const auto targets = random_targets(s.N, s.C, 91);
  std::vector<float> want(size_t(s.N * s.C), 0.0f);
  const double want_loss =
      softmax_xent_cpu(logits.data(), targets.data(), s.N, s.C, 1.0f / float(s.N), want.data());
  const std::vector<float> zeros(size_t(s.N * s.C), 0.0f);
  std::vector<float> first_loss, first_grad;
  for (int run = 0; run < 2; ++run) {
    Tensor loss = gpu.zeros({1});
    Guarded dlogits(gpu, {s.N, s.C}, zeros);
    softmax_xent(gpu, gpu.from({s.N, s.C}, logits), gpu.from({s.N}, targets), 1.0f, loss, 0,
                 &dlogits.tensor());
    const auto got_loss = gpu.read(loss), got = dlogits.read();
    EXPECT_NEAR(got_loss[0], want_loss, 1e-5 * want_loss);
    test::expect_close(got, want, 1e-5, name_of(s, gpu));
    if (run == 0) {
      first_loss = got_loss, first_grad = got;
      continue;
    }
    EXPECT_EQ(got_loss, first_loss);
    EXPECT_EQ(got, first_grad);
  }
}

// Logits 1e4 apart (a naive softmax overflows), huge and spread, all equal and very negative,
// and a target at a logit 2e4 below the row's maximum: finite, equal across backends and to the
// formula.
TEST(SoftmaxXent, FiniteForExtremeLogits) {
  const Shape2 s{4, 5};
  std::vector<float> logits = test::random_vector(size_t(s.N * s.C), 21);
  const std::vector<float> targets = {1.0f, 4.0f, 2.0f, 0.0f};
  for (int64_t c = 0; c < s.C; ++c) {
    logits[size_t(0 * s.C + c)] = c == 1 ? 1e4f : -1e4f;
    logits[size_t(1 * s.C + c)] = 3e4f * float(c);
    logits[size_t(2 * s.C + c)] = -2e4f;
    logits[size_t(3 * s.C + c)] = c == 0 ? -1e4f : 1e4f;
  }
  const std::vector<double> x(logits.begin(), logits.end());
  const double want = mean_of(xent_formula(x, targets, s));
  ASSERT_NEAR(want, (0.0 + 0.0 + std::log(5.0) + (2e4 + std::log(4.0))) / 4.0, 1e-6 * want);
  std::vector<float> grads[2];
  int which = 0;
  for (Context ctx : {Context::vulkan(), Context::cpu()}) {
    Tensor loss = ctx.zeros({1});
    Guarded dlogits(ctx, {s.N, s.C}, std::vector<float>(size_t(s.N * s.C), 0.0f));
    softmax_xent(ctx, ctx.from({s.N, s.C}, logits), ctx.from({s.N}, targets), 1.0f, loss, 0,
                 &dlogits.tensor());
    const float got = ctx.read(loss)[0];
    EXPECT_NEAR(got, want, 1e-6 * want) << name_of(s, ctx);
    grads[which] = dlogits.read();
    EXPECT_FALSE(test::has_nan(grads[which])) << name_of(s, ctx);
    test::expect_close(grads[which++], gradient_formula(logits, targets, s, 1.0 / 4.0),
                       ctx.is_cpu() ? 1e-6 : 1e-5, name_of(s, ctx));
  }
  test::expect_close(grads[0], grads[1], 1e-5, "extreme logits, vulkan against cpu");
}

// Without dlogits only the loss moves; N = 0 adds nothing.
TEST(SoftmaxXent, WithoutGradientAndOnNoRows) {
  for (Context ctx : {Context::vulkan(), Context::cpu()}) {
    const Shape2 s{6, 11};
    const auto logits = test::random_vector(size_t(s.N * s.C), 3);
    const auto targets = random_targets(s.N, s.C, 4);
    Tensor loss = ctx.zeros({1});
    softmax_xent(ctx, ctx.from({s.N, s.C}, logits), ctx.from({s.N}, targets), 2.0f, loss, 0,
                 nullptr);
    const std::vector<double> x(logits.begin(), logits.end());
    EXPECT_NEAR(ctx.read(loss)[0], 2.0 * mean_of(xent_formula(x, targets, s)), 1e-5)
        << name_of(s, ctx);
    Tensor none = ctx.from({1}, std::vector<float>{3.0f});
    softmax_xent(ctx, ctx.zeros({0, s.C}), ctx.zeros({0}), 1.0f, none, 0, nullptr);
    EXPECT_EQ(ctx.read(none)[0], 3.0f);
  }
}

// A target outside [0, C) or not an integer: the CPU refuses it by row; on Vulkan the loss is
// NaN, the bad rows' gradient stays as it was and the good rows' is the formula's.
TEST(SoftmaxXent, BadTargets) {
  const Shape2 s{5, 4};
  const auto logits = test::random_vector(size_t(s.N * s.C), 5);
  const auto before = test::random_vector(size_t(s.N * s.C), 6);
  Context cpu = Context::cpu(), gpu = Context::vulkan();
  for (float bad : {-1.0f, 4.0f, 2.5f, 1e9f, float(NAN)}) {
    std::vector<float> targets = {0.0f, 3.0f, bad, 1.0f, 2.0f};
    Tensor cpu_loss = cpu.zeros({1}), cpu_grad = cpu.zeros({s.N, s.C});
    const std::string message = test::error_message([&] {
      softmax_xent(cpu, cpu.from({s.N, s.C}, logits), cpu.from({s.N}, targets), 1.0f, cpu_loss, 0,
                   &cpu_grad);
    });
    EXPECT_EQ(message.rfind("softmax_xent: target ", 0), 0u) << message;
    EXPECT_NE(message.find(" of row 2 is not a class in [0, 4)"), std::string::npos) << message;
    Tensor loss = gpu.zeros({1});
    Guarded dlogits(gpu, {s.N, s.C}, before);
    softmax_xent(gpu, gpu.from({s.N, s.C}, logits), gpu.from({s.N}, targets), 1.0f, loss, 0,
                 &dlogits.tensor());
    EXPECT_TRUE(std::isnan(gpu.read(loss)[0])) << bad;
    const auto got = dlogits.read();
    targets[2] = 0.0f;  // the formula of the good rows
    const auto formula = gradient_formula(logits, targets, s, 1.0 / double(s.N));
    for (int64_t n = 0; n < s.N; ++n)
      for (int64_t c = 0; c < s.C; ++c) {
        const size_t i = size_t(n * s.C + c);
        if (n == 2)
          EXPECT_EQ(got[i], before[i]) << bad;
        else
          EXPECT_NEAR(got[i], before[i] + formula[i], 1e-6) << bad;
      }
  }
}

TEST(SoftmaxXent, RejectsBadShapes) {
  for (Context ctx : {Context::cpu(), Context::vulkan()}) {
    const int64_t N = 4, C = 3;
    Tensor logits = ctx.zeros({N, C}), targets = ctx.zeros({N}), loss = ctx.zeros({2}),
           dlogits = ctx.zeros({N, C});
    EXPECT_NO_THROW(softmax_xent(ctx, logits, targets, 1.0f, loss, 1, &dlogits));
    Tensor flat = ctx.zeros({N * C}), few = ctx.zeros({N - 1}), wide = ctx.zeros({N, C + 1}),
           no_classes = ctx.zeros({N, 0}), square = ctx.zeros({2, 1});
    EXPECT_THROW(softmax_xent(ctx, flat, targets, 1.0f, loss, 0, &dlogits), Error);
    EXPECT_THROW(softmax_xent(ctx, logits, few, 1.0f, loss, 0, &dlogits), Error);
    EXPECT_THROW(softmax_xent(ctx, logits, targets, 1.0f, loss, 0, &wide), Error);
    EXPECT_THROW(softmax_xent(ctx, no_classes, targets, 1.0f, loss, 0, nullptr), Error);
    EXPECT_THROW(softmax_xent(ctx, logits, targets, 1.0f, square, 0, nullptr), Error);
    EXPECT_THROW(softmax_xent(ctx, logits, targets, 1.0f, loss, -1, nullptr), Error);
    EXPECT_EQ(
        test::error_message([&] { softmax_xent(ctx, logits, targets, 1.0f, loss, 2, nullptr); }),
        "softmax_xent: loss_index 2 is outside loss [2]");
  }
}

}  // namespace
}  // namespace casg
