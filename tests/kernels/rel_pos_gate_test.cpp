// WavLM's gated relative position bias (kernels/rel_pos_gate.hpp): Vulkan against the CPU
// reference inside guard regions, and the gate's range.
#include "kernels/rel_pos_gate.hpp"

#include <string>
#include <tuple>

#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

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
}  // namespace casg
