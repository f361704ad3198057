// The VAE's sampling step (kernels/reparameterize.hpp) on both backends against the formula in
// double: random shapes, guard regions, temperatures 0 (the mean) to above 1; its backward
// against central differences of the formula.
#include "kernels/reparameterize.hpp"

#include <cmath>
#include <string>
#include <tuple>

#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

using test::Guarded;

TEST(Reparameterize, MatchesTheFormulaOnBothBackends) {
  Context gpu = Context::vulkan(), cpu = Context::cpu();
  uint32_t seed = 1;
  for (auto [B, S] : {std::tuple<int64_t, int64_t>{1, 1}, {1, 7}, {3, 13}, {2, 64}, {5, 257}})
    for (float temperature : {0.0f, 0.7f, 1.3f}) {
      const auto stats = test::random_vector(size_t(B * 2 * S), seed++, -3.0f, 3.0f);
      const auto eps = test::random_vector(size_t(B * S), seed++, -2.5f, 2.5f);
      std::vector<float> want(size_t(B * S));
      for (int64_t b = 0; b < B; ++b)
        for (int64_t s = 0; s < S; ++s) {
          const double mu = stats[size_t(b * 2 * S + s)], lv = stats[size_t(b * 2 * S + S + s)];
          want[size_t(b * S + s)] =
              float(mu + double(temperature) * std::exp(0.5 * lv) * eps[size_t(b * S + s)]);
        }
      for (Context* ctx : {&gpu, &cpu}) {
        const std::string what = std::to_string(B) + "x" + std::to_string(S) +
                                 " t=" + std::to_string(temperature) +
                                 (ctx->is_cpu() ? " cpu" : "");
        Guarded z(*ctx, {B, S});
        reparameterize(*ctx, ctx->from({B, 2 * S}, stats), ctx->from({B, S}, eps), temperature,
                       z.tensor());
        const auto got = z.read();
        test::expect_close(got, want, 1e-6, what);
        if (temperature == 0.0f)  // the mean itself, whatever the noise
          for (int64_t b = 0; b < B; ++b) EXPECT_EQ(got[size_t(b * S)], stats[size_t(b * 2 * S)]);
      }
    }
}

// L = Σ c · z with fixed random weights c: d L / d stats by central differences in double,
// against reparameterize_backward's, added onto a gradient that already holds values.
TEST(Reparameterize, BackwardMatchesFiniteDifferences) {
  Context gpu = Context::vulkan(), cpu = Context::cpu();
  uint32_t seed = 100;
  for (auto [B, S] : {std::tuple<int64_t, int64_t>{1, 1}, {2, 5}, {3, 17}})
    for (float temperature : {0.4f, 1.0f}) {
      const auto stats = test::random_vector(size_t(B * 2 * S), seed++, -2.0f, 2.0f);
      const auto eps = test::random_vector(size_t(B * S), seed++, -2.0f, 2.0f);
      const auto c = test::random_vector(size_t(B * S), seed++, -1.0f, 1.0f);
      const auto before = test::random_vector(size_t(B * 2 * S), seed++, -1.0f, 1.0f);
      std::vector<double> x(stats.begin(), stats.end());
      const auto loss = [&] {
        double l = 0;
        for (int64_t b = 0; b < B; ++b)
          for (int64_t s = 0; s < S; ++s) {
            const double mu = x[size_t(b * 2 * S + s)], lv = x[size_t(b * 2 * S + S + s)];
            l += c[size_t(b * S + s)] *
                 (mu + double(temperature) * std::exp(0.5 * lv) * eps[size_t(b * S + s)]);
          }
        return l;
      };
      std::vector<float> want = test::central_differences(x, loss);
      for (size_t i = 0; i < want.size(); ++i) want[i] += before[i];
      for (Context* ctx : {&gpu, &cpu}) {
        const std::string what =
            std::to_string(B) + "x" + std::to_string(S) + (ctx->is_cpu() ? " cpu" : "");
        Tensor st = ctx->from({B, 2 * S}, stats), z = ctx->zeros({B, S});
        reparameterize(*ctx, st, ctx->from({B, S}, eps), temperature, z);
        Tensor dstats = ctx->from({B, 2 * S}, before);
        reparameterize_backward(*ctx, st, z, ctx->from({B, S}, c), dstats);
        const auto got = ctx->read(dstats);
        EXPECT_FALSE(test::has_nan(got)) << what;
        test::expect_close(got, want, 1e-5, what);
      }
    }
}

TEST(Reparameterize, RejectsShapesThatDoNotMatch) {
  for (Context ctx : {Context::cpu(), Context::vulkan()}) {
    Tensor stats = ctx.zeros({2, 8}), eps = ctx.zeros({2, 4}), z = ctx.zeros({2, 4});
    EXPECT_NO_THROW(reparameterize(ctx, stats, eps, 1.0f, z));
    Tensor flat = ctx.zeros({8}), short_stats = ctx.zeros({2, 4}), bad_eps = ctx.zeros({2, 3});
    EXPECT_THROW(reparameterize(ctx, stats, eps, 1.0f, flat), Error);
    EXPECT_THROW(reparameterize(ctx, short_stats, eps, 1.0f, z), Error);
    EXPECT_THROW(reparameterize(ctx, stats, bad_eps, 1.0f, z), Error);
  }
}

}  // namespace
}  // namespace casg
