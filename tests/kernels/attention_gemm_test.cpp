#include "kernels/attention_gemm.hpp"

#include <algorithm>
#include <string>
#include <tuple>

#include "tests/kernels/attention_reference.hpp"
#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

using test::Guarded;

// attention_by_gemm (batched GEMMs and a softmax) against the same naive loop, on both backends:
// lengths that are and are not multiples of 4 (pad columns masked by the bias), one head and
// several, with a bias.
TEST(AttentionByGemm, MatchesNaiveLoop) {
  uint32_t seed = 50;
  for (auto [T, heads, dim] : {std::tuple<int64_t, int64_t, int64_t>{1, 1, 4},
                               {7, 3, 4},
                               {37, 2, 16},
                               {64, 4, 8},
                               {131, 4, 64}}) {
    const int64_t E = heads * dim, Tp = (T + 3) / 4 * 4;
    const auto q = test::random_vector(T * E, seed++, -2, 2),
               k = test::random_vector(T * E, seed++, -2, 2);
    const auto v = test::random_vector(T * E, seed++);
    const auto bias = test::random_vector(heads * T * T, seed++, -3, 3);
    std::vector<float> padded(size_t(heads * T * Tp), -1e30f);  // the bias, pad columns masked
    for (int64_t r = 0; r < heads * T; ++r)
      std::copy_n(bias.begin() + r * T, T, padded.begin() + r * Tp);
    const auto want = test::naive_attention(q, k, v, bias, 1, T, T, heads, E, false);
    for (int backend = 0; backend < 2; ++backend) {
      Context ctx = backend ? Context::vulkan() : Context::cpu();
      Tensor tq = ctx.from({T, E}, q), tk = ctx.from({T, E}, k), tv = ctx.from({T, E}, v);
      Tensor scores = ctx.from({heads, T, Tp}, padded);
      AttentionScratch scratch(ctx, T, E, heads);
      Guarded out(ctx, {T, E});
      attention_by_gemm(ctx, tq, tk, tv, heads, scores, scratch, out.tensor());
      test::expect_close(out.read(), want, 1e-4,
                         "attention_by_gemm T" + std::to_string(T) + " h" + std::to_string(heads) +
                             " d" + std::to_string(dim) + (backend ? " vulkan" : " cpu"));
    }
  }
}

}  // namespace
}  // namespace casg
