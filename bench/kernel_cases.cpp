#include "bench/kernel_cases.hpp"

#include <algorithm>
#include <optional>

#include "kernels/attention.hpp"
#include "kernels/conv1d.hpp"
#include "kernels/gemm.hpp"
#include "kernels/vq.hpp"
#include "runtime/kernel.hpp"

namespace casg::bench {
namespace {

std::vector<float> filled(int64_t n, float seed) {
  std::vector<float> v(static_cast<size_t>(n));
  for (int64_t i = 0; i < n; ++i) v[i] = static_cast<float>((i * 2654435761u) % 1000) * 1e-3f - 0.5f + seed;
  return v;
}

// C[M,N] = A[M,K]·B: B is [K,N] (the GEMM layout of linear weights) or, with rows_b, [N,K]
// (the PyTorch layout that the GEMV path streams for few rows). Without a variant, the one gemm()
// picks for the device; with one, that variant on Vulkan only (the CPU path has no variants).
Case gemm_case(const char* name, int64_t M, int64_t N, int64_t K, bool rows_b = false,
               std::optional<GemmVariant> variant = std::nullopt) {
  Case c;
  c.name = name;
  c.cpu = !variant;
  c.shape = std::to_string(M) + "x" + std::to_string(N) + "x" + std::to_string(K);
  c.flops = 2.0 * M * N * K;
  c.bytes = 4.0 * (M * K + K * N + M * N);
  c.setup = [=](Context& ctx) -> std::function<void()> {
    Tensor a = ctx.from({M, K}, filled(M * K, 0)), b = ctx.from({K, N}, filled(K * N, 0.1f));
    Tensor out = ctx.zeros({M, N});
    const GemmArgs g{.M = M, .N = N, .K = K, .trans_b = rows_b};
    if (variant)
      return [&ctx, a, b, out, g, v = *variant]() mutable { gemm(ctx, a, b, Tensor(), out, g, v); };
    return [&ctx, a, b, out, g]() mutable { gemm(ctx, a, b, Tensor(), out, g); };
  };
  return c;
}

// The speech encoder's Conv1d(64 -> 64, k31, replicate padding) over T frames.
Case conv1d_case(int64_t C, int64_t K, int64_t T) {
  Case c;
  c.name = "conv1d";
  c.shape = std::to_string(C) + "ch k" + std::to_string(K) + " T=" + std::to_string(T);
  c.flops = 2.0 * C * C * K * T;
  c.bytes = 4.0 * (2 * C * T + C * C * K);
  c.setup = [=](Context& ctx) -> std::function<void()> {
    Tensor x = ctx.from({1, C, T}, filled(C * T, 0)), w = ctx.from({C, C, K}, filled(C * C * K, 0.2f));
    Tensor bias = ctx.from({C}, filled(C, 0.1f)), y = ctx.zeros({1, C, T});
    const Conv1dArgs a{.pad_left = K / 2, .pad_right = K / 2, .padding = Padding::replicate};
    return [&ctx, x, w, bias, y, a]() mutable { conv1d_forward(ctx, x, w, bias, y, a); };
  };
  return c;
}

// Multi-head attention core over [1, T, heads * dim].
Case attention_case(int64_t heads, int64_t dim, int64_t T) {
  Case c;
  c.name = "attention";
  c.shape = std::to_string(heads) + "h x " + std::to_string(dim) + "d T=" + std::to_string(T);
  c.flops = 4.0 * heads * T * T * dim;
  c.bytes = 4.0 * 4 * T * heads * dim;
  c.setup = [=](Context& ctx) -> std::function<void()> {
    const int64_t E = heads * dim;
    Tensor q = ctx.from({1, T, E}, filled(T * E, 0)), k = ctx.from({1, T, E}, filled(T * E, 0.3f));
    Tensor v = ctx.from({1, T, E}, filled(T * E, 0.1f)), out = ctx.zeros({1, T, E});
    return [&ctx, q, k, v, out, heads]() mutable {
      attention(ctx, q, k, v, heads, Tensor(), false, out);
    };
  };
  return c;
}

// Nearest-code search: N vectors against a K x D codebook.
Case vq_case(int64_t N, int64_t K, int64_t D) {
  Case c;
  c.name = "vq";
  c.shape = std::to_string(N) + "x" + std::to_string(K) + " D=" + std::to_string(D);
  c.flops = 2.0 * N * K * D;
  c.bytes = 4.0 * (2 * N * D + K * D + N);
  c.setup = [=](Context& ctx) -> std::function<void()> {
    const auto codes = filled(K * D, 0.05f);
    auto cb = std::make_shared<VqCodebook>(pack_codebook(ctx, codes.data(), K, D));
    Tensor x = ctx.from({N, D}, filled(N * D, 0)), idx = ctx.zeros({N}), qz = ctx.zeros({N, D});
    return [&ctx, cb, x, idx, qz]() mutable { vq_search(ctx, x, *cb, idx, &qz); };
  };
  return c;
}

// Device buffer-to-buffer copy bandwidth (vkCmdCopyBuffer; on the CPU, memcpy): the ceiling the
// table measures every kernel's GB/s against.
Case copy_case(int64_t n) {
  Case c;
  c.name = "copy";
  c.shape = std::to_string(n * 4 >> 20) + " MiB";
  c.bytes = 2.0 * 4 * n;  // read and write
  c.setup = [=](Context& ctx) -> std::function<void()> {
    Tensor a = ctx.from({n}, filled(n, 0)), b = ctx.empty({n});
    if (ctx.is_cpu())
      return [a, b]() mutable { std::copy(a.data(), a.data() + a.numel(), b.data()); };
    return [&ctx, a, b]() { ctx.sequence().copy(a.buffer(), b.buffer(), a.bytes()); };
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
      // both GEMM variants, whatever the device's default (kernels/gemm.hpp)
      gemm_case("gemm_reg", 1024, 1024, 1024, false, GemmVariant::register_tiles),
      gemm_case("gemm_tiled", 1024, 1024, 1024, false, GemmVariant::shared_tiles),
      gemm_case("gemm_reg", 256, 3072, 2286, false, GemmVariant::register_tiles),
      gemm_case("gemm_tiled", 256, 3072, 2286, false, GemmVariant::shared_tiles),
      conv1d_case(64, 31, 512),
      attention_case(4, 64, 256),
      vq_case(4096, 512, 256),
      copy_case(8 << 20),
      dispatch_case(),
  };
}

}  // namespace casg::bench
