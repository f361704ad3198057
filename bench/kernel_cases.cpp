#include "bench/kernel_cases.hpp"

#include "kernels/gemm.hpp"
#include "runtime/kernel.hpp"

namespace casg::bench {
namespace {

std::vector<float> filled(int64_t n, float seed) {
  std::vector<float> v(static_cast<size_t>(n));
  for (int64_t i = 0; i < n; ++i) v[i] = static_cast<float>((i * 2654435761u) % 1000) * 1e-3f - 0.5f + seed;
  return v;
}

// C[M,N] = A[M,K]·B: B is [K,N] (the GEMM layout of linear weights) or, with rows_b, [N,K]
// (the PyTorch layout that the GEMV path streams for few rows).
Case gemm_case(const char* name, int64_t M, int64_t N, int64_t K, bool rows_b = false) {
  Case c;
  c.name = name;
  c.shape = std::to_string(M) + "x" + std::to_string(N) + "x" + std::to_string(K);
  c.flops = 2.0 * M * N * K;
  c.bytes = 4.0 * (M * K + K * N + M * N);
  c.setup = [=](Context& ctx) -> std::function<void()> {
    Tensor a = ctx.from({M, K}, filled(M * K, 0)), b = ctx.from({K, N}, filled(K * N, 0.1f));
    Tensor out = ctx.zeros({M, N});
    GemmArgs g;
    g.M = M;
    g.N = N;
    g.K = K;
    g.trans_b = rows_b;
    return [&ctx, a, b, out, g]() mutable { gemm(ctx, a, b, Tensor(), out, g); };
  };
  return c;
}

// An empty kernel: the cost of one dispatch inside a submission.
Case dispatch_case() {
  Case c;
  c.name = "dispatch";
  c.shape = "empty";
  c.cpu = false;
  c.setup = [](Context& ctx) -> std::function<void()> {
    Tensor t = ctx.zeros({1});
    struct NoPush {
      uint32_t unused;
    };
    return [&ctx, t]() {
      ctx.sequence().dispatch(ctx.device().kernel("empty"), {vk::in(t.buffer())}, NoPush{0},
                              {1, 1, 1});
    };
  };
  return c;
}

}  // namespace

std::vector<Case> kernel_cases() {
  return {
      gemm_case("gemm", 1024, 1024, 1024),
      gemm_case("gemm", 256, 3072, 2286),  // the GRU input projection over 256 frames
      gemm_case("gemv", 1, 3072, 1024, true),    // one GRU recurrent step at batch 1
      dispatch_case(),
  };
}

}  // namespace casg::bench
