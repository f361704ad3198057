// Transposes (kernels/transpose.hpp) on both backends: the CPU reference against the index rule,
// Vulkan against the CPU bit for bit (a transpose moves floats, it computes nothing), ragged
// shapes around the 8 x 8 tiles, head splits with padded rows, and grids of more than 65535
// workgroups.
#include "kernels/transpose.hpp"

#include <string>
#include <tuple>

#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

using test::Guarded;

std::string dims(int64_t a, int64_t b, int64_t c, int64_t d = 1) {
  return std::to_string(a) + "x" + std::to_string(b) + "x" + std::to_string(c) + "x" +
         std::to_string(d);
}

// y[b, c, r, e] = x[b, r, c, e], y with out_rows rows per (b, c) and `fill` past `rows`.
std::vector<float> naive(const std::vector<float>& x, int64_t B, int64_t R, int64_t C, int64_t E,
                         int64_t out_rows, float fill) {
  std::vector<float> y(size_t(B * C * out_rows * E), fill);
  for (int64_t b = 0; b < B; ++b)
    for (int64_t r = 0; r < R; ++r)
      for (int64_t c = 0; c < C; ++c)
        for (int64_t e = 0; e < E; ++e)
          y[size_t(((b * C + c) * out_rows + r) * E + e)] =
              x[size_t(((b * R + r) * C + c) * E + e)];
  return y;
}

TEST(Transpose, MatchesTheIndexRuleOnRaggedShapes) {
  Context gpu = Context::vulkan(), cpu = Context::cpu();
  uint32_t seed = 1;
  for (auto [B, R, C] : {std::tuple<int64_t, int64_t, int64_t>{1, 1, 1},
                         {1, 1, 9},
                         {1, 7, 1},
                         {1, 7, 13},
                         {2, 33, 9},
                         {3, 8, 16},
                         {2, 64, 65},
                         {1, 512, 300}}) {
    SCOPED_TRACE(dims(B, R, C));
    const auto x = test::random_vector(size_t(B * R * C), seed++);
    const auto want = naive(x, B, R, C, 1, R, 0.0f);
    std::vector<float> ref(x.size());
    transpose_cpu(x.data(), B, R, C, 1, ref.data());
    EXPECT_EQ(ref, want);
    for (Context* ctx : {&gpu, &cpu}) {
      const bool batched = B > 1;
      Guarded y(*ctx, batched ? Shape{B, C, R} : Shape{C, R});
      transpose(*ctx, ctx->from(batched ? Shape{B, R, C} : Shape{R, C}, x), y.tensor());
      EXPECT_EQ(y.read(), want) << (ctx->is_cpu() ? "cpu" : "vulkan");
    }
  }
}

TEST(Transpose, BlocksSplitHeadsIntoPaddedRows) {
  Context gpu = Context::vulkan(), cpu = Context::cpu();
  uint32_t seed = 30;
  // [B, T, H, hd] -> [B, H, Tp, hd]: inner 1 takes the tiled path, the others the flat one.
  for (auto [B, T, H, hd, pad] :
       {std::tuple<int64_t, int64_t, int64_t, int64_t, int64_t>{1, 37, 3, 5, 0},
        {1, 37, 3, 5, 3},
        {2, 1, 1, 1, 0},
        {2, 13, 7, 1, 2},
        {3, 31, 4, 64, 1},
        {1, 8, 8, 2, 0}}) {
    SCOPED_TRACE(dims(B, T, H, hd) + " pad " + std::to_string(pad));
    const int64_t Tp = T + pad;
    const auto x = test::random_vector(size_t(B * T * H * hd), seed++);
    const std::vector<float> init(size_t(B * H * Tp * hd), 9.0f);  // the pad rows keep these
    const auto want = naive(x, B, T, H, hd, Tp, 9.0f);
    std::vector<float> ref = init;
    transpose_cpu(x.data(), B, T, H, hd, ref.data(), Tp);
    EXPECT_EQ(ref, want);
    for (Context* ctx : {&gpu, &cpu}) {
      Guarded y(*ctx, {B, H, Tp, hd}, init);
      transpose_blocks(*ctx, ctx->from({B * T, H * hd}, x), T, H, hd, y.tensor(), pad ? Tp : 0);
      EXPECT_EQ(y.read(), want) << (ctx->is_cpu() ? "cpu" : "vulkan");
    }
  }
}

// More than 65535 tiles (inner 1) or groups of 64 (inner > 1): the grid's second row.
TEST(Transpose, LargeGridsUseTheSecondRow) {
  Context gpu = Context::vulkan();
  for (auto [R, C, E] : {std::tuple<int64_t, int64_t, int64_t>{2053, 2089, 1}, {1031, 1021, 5}}) {
    SCOPED_TRACE(dims(1, R, C, E));
    const auto x = test::random_vector(size_t(R * C * E), uint32_t(R));
    Guarded y(gpu, {C, R, E});
    transpose_blocks(gpu, gpu.from({R, C * E}, x), R, C, E, y.tensor());
    EXPECT_EQ(y.read(), naive(x, 1, R, C, E, R, 0.0f));
  }
}

TEST(Transpose, RejectsShapesThatDoNotMatch) {
  for (Context ctx : {Context::cpu(), Context::vulkan()}) {
    Tensor x = ctx.zeros({2, 3, 5});
    Tensor wrong = ctx.zeros({2, 3, 5}), flat = ctx.zeros({30}), ok = ctx.zeros({2, 5, 3});
    EXPECT_NO_THROW(transpose(ctx, x, ok));
    EXPECT_THROW(transpose(ctx, x, wrong), Error);
    EXPECT_THROW(transpose(ctx, flat, ok), Error);
    EXPECT_THROW(transpose_blocks(ctx, x, 4, 2, 1, ok), Error);     // 30 floats: not [4, 2] blocks
    EXPECT_THROW(transpose_blocks(ctx, x, 3, 5, 4, ok), Error);     // nor [3, 5, 4]
    EXPECT_THROW(transpose_blocks(ctx, x, 3, 5, 1, ok, 2), Error);  // out_rows < rows
    EXPECT_THROW(transpose_blocks(ctx, x, 3, 5, 1, flat, 4), Error);  // 40 floats do not fit 30
  }
}

}  // namespace
}  // namespace casg
