// The least-squares GAN loss (kernels/lsgan.hpp) on both backends against the formula in double:
// random shapes (one score, primes, more than one workgroup), both targets, a loss slot that
// already holds a value and a gradient that already holds values (both are added to), guard
// regions around the gradient; its gradient against central differences of the formula.
#include "kernels/lsgan.hpp"

#include <string>

#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

using test::Guarded;

double lsgan_formula(const std::vector<double>& s, float target, float weight) {
  double sum = 0;
  for (double v : s) sum += (v - target) * (v - target);
  return weight * sum / double(s.size());
}

TEST(Lsgan, MatchesTheFormulaOnBothBackends) {
  Context gpu = Context::vulkan(), cpu = Context::cpu();
  uint32_t seed = 1;
  for (const Shape& shape :
       {Shape{1}, Shape{1, 1, 7}, Shape{3, 1, 13}, Shape{2, 1, 257}, Shape{5, 1, 1031}})
    for (float target : {0.0f, 1.0f}) {
      const int64_t n = shape_numel(shape);
      const float weight = 0.37f;
      const auto scores = test::random_vector(size_t(n), seed++, -2.0f, 3.0f);
      const auto before = test::random_vector(size_t(n), seed++);
      const std::vector<double> s(scores.begin(), scores.end());
      const double want_loss = 0.25 + lsgan_formula(s, target, weight);
      std::vector<float> want_grad(static_cast<size_t>(n));
      for (int64_t i = 0; i < n; ++i)
        want_grad[size_t(i)] =
            float(before[size_t(i)] + weight * 2.0 * (s[size_t(i)] - target) / double(n));
      for (Context* ctx : {&gpu, &cpu}) {
        const std::string what = shape_str(shape) + " target " + std::to_string(target) +
                                 (ctx->is_cpu() ? " cpu" : " vulkan");
        Tensor loss = ctx->from({3}, {0.0f, 0.25f, 0.0f});
        Guarded grad(*ctx, shape, before);
        lsgan_loss(*ctx, ctx->from(shape, scores), target, weight, loss, 1, &grad.tensor());
        const auto l = ctx->read(loss);
        const auto g = grad.read();
        EXPECT_NEAR(l[1], want_loss, 1e-5 * want_loss) << what;
        EXPECT_EQ(l[0], 0.0f) << what;
        EXPECT_EQ(l[2], 0.0f) << what;
        test::expect_close(g, want_grad, 1e-6, what);
        // The value alone, without a gradient.
        Tensor alone = ctx->zeros({1});
        lsgan_loss(*ctx, ctx->from(shape, scores), target, weight, alone, 0, nullptr);
        EXPECT_NEAR(ctx->read(alone)[0], want_loss - 0.25, 1e-5 * want_loss) << what;
      }
    }
}

TEST(Lsgan, GradientMatchesFiniteDifferences) {
  Context gpu = Context::vulkan(), cpu = Context::cpu();
  uint32_t seed = 50;
  for (int64_t n : {1, 2, 11, 97})
    for (float target : {0.0f, 1.0f}) {
      const float weight = 1.7f;
      const auto scores = test::random_vector(size_t(n), seed++, -1.5f, 1.5f);
      std::vector<double> s(scores.begin(), scores.end());
      const std::vector<float> want =
          test::central_differences(s, [&] { return lsgan_formula(s, target, weight); });
      for (Context* ctx : {&gpu, &cpu}) {
        const std::string what = std::to_string(n) + (ctx->is_cpu() ? " cpu" : " vulkan");
        Tensor loss = ctx->zeros({1}), grad = ctx->zeros({n});
        lsgan_loss(*ctx, ctx->from({n}, scores), target, weight, loss, 0, &grad);
        const auto got = ctx->read(grad);
        EXPECT_FALSE(test::has_nan(got)) << what;
        test::expect_close(got, want, 1e-5, what);
      }
    }
}

TEST(Lsgan, RejectsBadArguments) {
  for (Context ctx : {Context::cpu(), Context::vulkan()}) {
    Tensor scores = ctx.zeros({2, 1, 5}), loss = ctx.zeros({2}), grad = ctx.zeros({2, 1, 5});
    EXPECT_NO_THROW(lsgan_loss(ctx, scores, 1.0f, 1.0f, loss, 1, &grad));
    Tensor empty = ctx.zeros({0}), bad_grad = ctx.zeros({2, 5});
    EXPECT_NE(test::error_message([&] {
                lsgan_loss(ctx, empty, 1.0f, 1.0f, loss, 0, nullptr);
              }).find("lsgan_loss"),
              std::string::npos);
    EXPECT_THROW(lsgan_loss(ctx, scores, 1.0f, 1.0f, loss, 2, nullptr), Error);
    EXPECT_THROW(lsgan_loss(ctx, scores, 1.0f, 1.0f, loss, -1, nullptr), Error);
    EXPECT_THROW(lsgan_loss(ctx, scores, 1.0f, 1.0f, loss, 0, &bad_grad), Error);
  }
}

}  // namespace
}  // namespace casg
