// The two kernels WavLM added (kernels/transpose, kernels/rel_pos_gate): Vulkan against the CPU
// reference, outputs inside guard regions.
#include <gtest/gtest.h>

#include "../kernels/harness.hpp"
#include "kernels/rel_pos_gate.hpp"
#include "kernels/transpose.hpp"

using namespace casg;

namespace {

TEST(Transpose, MatchesCpuOnRaggedShapes) {
  Context vk = Context::vulkan();
  for (auto [B, R, C] : {std::tuple{1, 1, 1}, {1, 7, 13}, {2, 33, 9}, {1, 512, 300}, {3, 8, 16}}) {
    SCOPED_TRACE(std::to_string(B) + "x" + std::to_string(R) + "x" + std::to_string(C));
    const auto x = test::random_vector(size_t(B * R * C), 3);
    std::vector<float> want(x.size());
    transpose_cpu(x.data(), B, R, C, 1, want.data());
    for (int64_t i = 0; i < R; ++i)  // the reference itself: element (0, i, 0)
      EXPECT_EQ(want[size_t(i)], x[size_t(i * C)]);
    Tensor xt = vk.from({B, R, C}, x);
    test::Guarded y(vk, {B, C, R});
    transpose(vk, xt, y.tensor());
    EXPECT_EQ(y.read(), want);
  }
}

TEST(Transpose, BlocksSplitHeads) {
  Context vk = Context::vulkan();
  const int64_t T = 37, H = 3, hd = 5;  // [T, H, hd] -> [H, T, hd]
  const auto x = test::random_vector(size_t(T * H * hd), 4);
  std::vector<float> want(x.size());
  for (int64_t t = 0; t < T; ++t)
    for (int64_t h = 0; h < H; ++h)
      for (int64_t d = 0; d < hd; ++d)
        want[size_t((h * T + t) * hd + d)] = x[size_t((t * H + h) * hd + d)];
  for (Context* ctx : {&vk}) {
    Tensor xt = ctx->from({T, H * hd}, x);
    test::Guarded y(*ctx, {H, T, hd});
    transpose_blocks(*ctx, xt, T, H, hd, y.tensor());
    EXPECT_EQ(y.read(), want);
  }
  {  // into padded rows [H, T + 3, hd]: the pad rows stay as they were
    std::vector<float> init(size_t(H * (T + 3) * hd), 9.0f), padded = init;
    for (int64_t h = 0; h < H; ++h)
      for (int64_t t = 0; t < T; ++t)
        for (int64_t d = 0; d < hd; ++d)
          padded[size_t((h * (T + 3) + t) * hd + d)] = want[size_t((h * T + t) * hd + d)];
    test::Guarded y(vk, {H, T + 3, hd}, init);
    transpose_blocks(vk, vk.from({T, H * hd}, x), T, H, hd, y.tensor(), T + 3);
    EXPECT_EQ(y.read(), padded);
    std::vector<float> yc = init;
    transpose_cpu(x.data(), 1, T, H, hd, yc.data(), T + 3);
    EXPECT_EQ(yc, padded);
  }
  Context cpu = Context::cpu();
  Tensor xc = cpu.from({T, H * hd}, x), yc = cpu.zeros({H, T, hd});
  transpose_blocks(cpu, xc, T, H, hd, yc);
  EXPECT_EQ(cpu.read(yc), want);
}

TEST(RelPosGate, MatchesCpu) {
  Context vk = Context::vulkan();
  for (auto [H, T, Tk] : {std::tuple{1, 1, 1}, {4, 99, 100}, {12, 300, 300}, {2, 5, 12}}) {
    SCOPED_TRACE(std::to_string(H) + " heads, T " + std::to_string(T) + ", Tk " +
                 std::to_string(Tk));
    const auto rel = test::random_vector(size_t((2 * T - 1) * H), 1, -2, 2);
    const auto logits = test::random_vector(size_t(T * H * 2), 2, -3, 3);
    const auto cst = test::random_vector(size_t(H), 3, 0.5, 1.5);
    std::vector<float> want(size_t(H * T * Tk));
    rel_pos_gate_cpu(rel.data(), logits.data(), cst.data(), H, T, Tk, want.data());
    EXPECT_EQ(want.back(), Tk > T ? kMasked : want.back());
    test::Guarded out(vk, {H, T, Tk});
    rel_pos_gate(vk, vk.from({2 * T - 1, H}, rel), vk.from({T, H, 2}, logits), vk.from({H}, cst),
                 out.tensor());
    test::expect_close(out.read(), want, 1e-6, "gated bias");
  }
  // The gate's range: a * (b * c - 1) + 2 with a, b in (0, 1).
  std::vector<float> one(1);
  const float rel1 = 1.0f, big[2] = {30.0f, 30.0f}, c = 1.5f;
  rel_pos_gate_cpu(&rel1, big, &c, 1, 1, 1, one.data());
  EXPECT_NEAR(one[0], 2.5f, 1e-5);
}

}  // namespace
