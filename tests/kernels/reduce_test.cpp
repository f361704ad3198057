// Sum reductions (kernels/reduce.hpp) on both backends against a sum in double: one and two
// passes, squares, scale, accumulate, the output index, and bitwise reproducibility.
#include "kernels/reduce.hpp"

#include <cmath>
#include <string>

#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

using test::Guarded;

// A float sum of n values is within a few float epsilons per level of its tree of the exact one.
double bound(const std::vector<float>& x, bool squares) {
  double s = 0;
  for (float v : x) s += squares ? double(v) * v : std::fabs(double(v));
  return 1e-5 * s + 1e-30;
}

double exact(const std::vector<float>& x, bool squares) {
  double s = 0;
  for (float v : x) s += squares ? double(v) * v : double(v);
  return s;
}

// Sizes: one element, primes, either side of one workgroup (256) and of the one-pass limit
// (256 lanes x 1024 groups), and past it, where a workgroup loops over more than 256.
const int64_t kSizes[] = {1, 2, 97, 255, 256, 257, 65537, 262144, 262145, 1000003};

TEST(Reduce, SumsMatchDoubleOnBothBackends) {
  Context gpu = Context::vulkan(), cpu = Context::cpu();
  uint32_t seed = 1;
  for (int64_t n : kSizes)
    for (bool squares : {false, true}) {
      const auto x = test::random_vector(size_t(n), seed++);
      const double want = 0.5 * exact(x, squares);
      for (Context* ctx : {&gpu, &cpu}) {
        SCOPED_TRACE("n=" + std::to_string(n) + (squares ? " squares" : "") +
                     (ctx->is_cpu() ? " cpu" : ""));
        // out[2] of five; the other four keep their values.
        Guarded out(*ctx, {5}, {10, 11, 12, 13, 14});
        reduce_sum(*ctx, ctx->from({n}, x), out.tensor(), 2, 0.5f, squares);
        const auto got = out.read();
        EXPECT_NEAR(got[2], want, 0.5 * bound(x, squares));
        EXPECT_EQ(got[0], 10.0f);
        EXPECT_EQ(got[1], 11.0f);
        EXPECT_EQ(got[3], 13.0f);
        EXPECT_EQ(got[4], 14.0f);
        EXPECT_TRUE(std::isfinite(got[2]));
      }
    }
}

TEST(Reduce, AccumulateAddsToTheOutput) {
  const auto x = test::random_vector(300001, 7);
  for (Context ctx : {Context::cpu(), Context::vulkan()}) {
    Tensor out = ctx.from({1}, std::vector<float>{3.0f});
    reduce_sum(ctx, ctx.from({300001}, x), out, 0, 1.0f, false, true);
    EXPECT_NEAR(ctx.read(out)[0], 3.0 + exact(x, false), bound(x, false));
  }
}

TEST(Reduce, EmptyInputsSumToZero) {
  for (Context ctx : {Context::cpu(), Context::vulkan()}) {
    Tensor out = ctx.from({2}, std::vector<float>{5.0f, 6.0f}), none = ctx.zeros({0});
    reduce_sum(ctx, none, out, 0);
    reduce_sum(ctx, none, out, 1, 1.0f, false, true);
    EXPECT_EQ(ctx.read(out), (std::vector<float>{0.0f, 6.0f}));
  }
}

// The global gradient norm: many tensors, empty ones among them, into one value.
TEST(Reduce, SumOfSquaresOverManyTensors) {
  const std::vector<int64_t> sizes{1, 0, 257, 262145, 31, 0, 1000003};
  std::vector<std::vector<float>> xs;
  std::vector<float> all;
  for (size_t i = 0; i < sizes.size(); ++i) {
    xs.push_back(test::random_vector(size_t(sizes[i]), uint32_t(20 + i)));
    all.insert(all.end(), xs.back().begin(), xs.back().end());
  }
  for (Context ctx : {Context::cpu(), Context::vulkan()}) {
    SCOPED_TRACE(ctx.is_cpu() ? "cpu" : "vulkan");
    std::vector<Tensor> ts;
    for (size_t i = 0; i < xs.size(); ++i) ts.push_back(ctx.from({sizes[i]}, xs[i]));
    std::vector<const Tensor*> ptrs;
    for (const Tensor& t : ts) ptrs.push_back(&t);
    Guarded out(ctx, {3}, {1, 2, 3});
    sum_of_squares(ctx, ptrs, out.tensor(), 1, 2.0f, true);
    const auto got = out.read();
    EXPECT_NEAR(got[1], 2.0 + 2.0 * exact(all, true), 2.0 * bound(all, true));
    EXPECT_EQ(got[0], 1.0f);
    EXPECT_EQ(got[2], 3.0f);
  }
}

// A fixed order on each backend: the same input sums to the same bits every time.
TEST(Reduce, ResultsAreBitwiseReproducible) {
  const auto x = test::random_vector(1000003, 9);
  for (Context ctx : {Context::cpu(), Context::vulkan()}) {
    Tensor tx = ctx.from({1000003}, x), a = ctx.zeros({1}), b = ctx.zeros({1});
    reduce_sum(ctx, tx, a, 0, 1.0f, true);
    reduce_sum(ctx, tx, b, 0, 1.0f, true);
    EXPECT_EQ(ctx.read(a), ctx.read(b));
  }
}

TEST(Reduce, RejectsAnIndexOutsideTheOutput) {
  for (Context ctx : {Context::cpu(), Context::vulkan()}) {
    Tensor x = ctx.zeros({4}), out = ctx.zeros({2});
    EXPECT_THROW(reduce_sum(ctx, x, out, 2), Error);
    EXPECT_THROW(reduce_sum(ctx, x, out, -1), Error);
    EXPECT_THROW(sum_of_squares(ctx, {&x}, out, 5), Error);
  }
}

}  // namespace
}  // namespace casg
