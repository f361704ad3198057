#include "bench/kernel_cases.hpp"

#include <algorithm>
#include <functional>

#include "kernels/attention.hpp"
#include "kernels/attention_gemm.hpp"
#include "kernels/conv1d.hpp"
#include "kernels/gemm.hpp"
#include "kernels/gemv_packed.hpp"
#include "kernels/mdn.hpp"
#include "kernels/philox.hpp"
#include "kernels/softmax_xent.hpp"
#include "kernels/token_sample.hpp"
#include "kernels/tuner.hpp"
#include "kernels/vq.hpp"
#include "runtime/kernel.hpp"

namespace casg::bench {
namespace {

std::vector<float> filled(int64_t n, float seed) {
  std::vector<float> v(static_cast<size_t>(n));
  for (int64_t i = 0; i < n; ++i)
    v[i] = static_cast<float>((i * 2654435761u) % 1000) * 1e-3f - 0.5f + seed;
  return v;
}

// The device's variants, changed by `force` (kernels/variants.hpp): a benchmark of one variant.
using Force = std::function<void(KernelVariants&)>;
KernelVariants forced(Context& ctx, const Force& force) {
  KernelVariants v = device_variants(ctx);
  if (force) force(v);
  return v;
}

// C[M,N] = A[M,K]·B: B is [K,N] (the GEMM layout of linear weights) or, with rows_b, [N,K]
// (the PyTorch layout that the GEMV path streams for few rows). With the device's variants, or
// those `force` sets (on Vulkan only: the CPU path has none).
Case gemm_case(const char* name, int64_t M, int64_t N, int64_t K, bool rows_b = false,
               Force force = {}) {
  Case c;
  c.name = name;
  c.cpu = !force;
  c.shape = std::to_string(M) + "x" + std::to_string(N) + "x" + std::to_string(K);
  c.flops = 2.0 * M * N * K;
  c.bytes = 4.0 * (M * K + K * N + M * N);
  c.setup = [=](Context& ctx) -> std::function<void()> {
    Tensor a = ctx.from({M, K}, filled(M * K, 0)), b = ctx.from({K, N}, filled(K * N, 0.1f));
    Tensor out = ctx.zeros({M, N});
    const GemmArgs g{.M = M, .N = N, .K = K, .trans_b = rows_b};
    if (ctx.is_cpu()) return [&ctx, a, b, out, g]() mutable { gemm(ctx, a, b, Tensor(), out, g); };
    return [&ctx, a, b, out, g, v = forced(ctx, force)]() mutable {
      gemm(ctx, a, b, Tensor(), out, g, v);
    };
  };
  c.variant = [=](Context& ctx) {
    const KernelVariants v = forced(ctx, force);
    return rows_b && takes_gemv_path(M) ? v.gemv_for(WeightFormat::f32, M).name() : v.gemm.name();
  };
  return c;
}

// gemm_case's GEMV (few rows, B [N,K]) on weights packed as f16 or q8: the same product with
// fewer bytes per weight. The bytes are what it reads: packed weights, scales, A, C.
Case gemv_packed_case(const char* name, int64_t M, int64_t N, int64_t K, WeightFormat format) {
  Case c;
  c.name = name;
  c.shape = std::to_string(M) + "x" + std::to_string(N) + "x" + std::to_string(K);
  c.flops = 2.0 * M * N * K;
  const double per_weight = format == WeightFormat::f16 ? 2.0 : 1.0 + 4.0 / kQ8Block;
  c.bytes = per_weight * N * K + 4.0 * (M * K + M * N);
  c.setup = [=](Context& ctx) -> std::function<void()> {
    const auto w = filled(N * K, 0.1f);
    auto packed =
        std::make_shared<PackedMatrix>(pack_matrix(ctx, quantize(w.data(), N, K, format)));
    Tensor a = ctx.from({M, K}, filled(M * K, 0)), out = ctx.zeros({M, N});
    const GemmArgs g{.M = M, .N = N, .K = K};
    return [&ctx, a, packed, out, g]() mutable { gemv_packed(ctx, a, *packed, Tensor(), out, g); };
  };
  c.variant = [=](Context& ctx) { return device_variants(ctx).gemv_for(format, M).name(); };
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
    Tensor x = ctx.from({1, C, T}, filled(C * T, 0)),
           w = ctx.from({C, C, K}, filled(C * C * K, 0.2f));
    Tensor bias = ctx.from({C}, filled(C, 0.1f)), y = ctx.zeros({1, C, T});
    const Conv1dArgs a{.pad_left = K / 2, .pad_right = K / 2, .padding = Padding::replicate};
    return [&ctx, x, w, bias, y, a]() mutable { conv1d_forward(ctx, x, w, bias, y, a); };
  };
  c.variant = [](Context& ctx) { return device_variants(ctx).conv1d.name(); };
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
  c.variant = [](Context& ctx) { return device_variants(ctx).attention.name(); };
  return c;
}

// attention_case's product through batched GEMMs and a softmax (kernels/attention_gemm.hpp), as
// WavLM runs it: the head-major transposes, the score matrix and both products included.
Case attention_gemm_case(int64_t heads, int64_t dim, int64_t T) {
  Case c = attention_case(heads, dim, T);
  c.name = "attention_gemm";
  c.variant = nullptr;                 // the GEMMs' variants, not attention.comp's tile
  c.bytes += 4.0 * 2 * heads * T * T;  // the score matrix, written and read back
  c.setup = [=](Context& ctx) -> std::function<void()> {
    const int64_t E = heads * dim;
    Tensor q = ctx.from({T, E}, filled(T * E, 0)), k = ctx.from({T, E}, filled(T * E, 0.3f));
    Tensor v = ctx.from({T, E}, filled(T * E, 0.1f)), out = ctx.zeros({T, E});
    auto scratch = std::make_shared<AttentionScratch>(ctx, T, E, heads);
    Tensor scores = ctx.zeros({heads, T, scratch->Tp});  // no bias (T is a multiple of 4)
    return [&ctx, q, k, v, out, scores, scratch, heads]() mutable {
      attention_by_gemm(ctx, q, k, v, heads, scores, *scratch, out);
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
  c.variant = [](Context& ctx) { return device_variants(ctx).vq.name(); };
  return c;
}

// The mixture-density head over the prediction of a ZEGGS skeleton (15 + 15 · 75 dims), K
// components: its NLL with the gradient over a training batch's rows (16 windows of 64 frames),
// and one frame's draw for a batch of streams.
Case mdn_nll_case(int64_t N, int64_t K, int64_t D) {
  Case c;
  c.name = "mdn_nll";
  c.shape = std::to_string(N) + "x" + std::to_string(K) + " D=" + std::to_string(D);
  const int64_t W = mdn_head_width(K, D);
  c.flops = 10.0 * N * W;
  c.bytes = 4.0 * (3 * N * W + N * D);  // the head twice (density and gradient), dhead
  c.setup = [=](Context& ctx) -> std::function<void()> {
    Tensor head = ctx.from({N, W}, filled(N * W, 0)), target = ctx.from({N, D}, filled(N * D, 0));
    Tensor loss = ctx.zeros({1}), dhead = ctx.zeros({N, W});
    return [&ctx, head, target, loss, dhead, K]() mutable {
      mdn_nll(ctx, head, target, K, {}, 1.0f, loss, &dhead);
    };
  };
  return c;
}

Case mdn_sample_case(int64_t B, int64_t K, int64_t D) {
  Case c;
  c.name = "mdn_sample";
  c.shape = std::to_string(B) + "x" + std::to_string(K) + " D=" + std::to_string(D);
  c.flops = 30.0 * B * D;
  c.bytes = 4.0 * (B * (K + 2 * D) + B * D);  // the logits, one component's means and sigmas
  c.setup = [=](Context& ctx) -> std::function<void()> {
    const int64_t W = mdn_head_width(K, D);
    std::vector<RngStream> items;
    for (int64_t b = 0; b < B; ++b) items.push_back({1, uint32_t(b)});
    Tensor head = ctx.from({B, W}, filled(B * W, 0)), keys = philox_keys(ctx, items);
    Tensor out = ctx.zeros({B, D});
    return [&ctx, head, keys, out, K, frame = uint32_t(0)]() mutable {
      mdn_sample(ctx, head, keys, K, {}, frame++, 1.0f, out);
    };
  };
  return c;
}

// SEM codes as tokens over a 512-code codebook of 64-dim codes: the cross-entropy with its
// gradient over a training batch's code rows (16 windows of 64 frames, a code every 4), and one
// code step's draw for a batch of streams (all codes, or a top k).
Case softmax_xent_case(int64_t N, int64_t C) {
  Case c;
  c.name = "softmax_xent";
  c.shape = std::to_string(N) + "x" + std::to_string(C);
  c.flops = 8.0 * N * C;
  c.bytes = 4.0 * (3 * N * C + 2 * N);  // the logits, dlogits read and written, targets, rows
  c.setup = [=](Context& ctx) -> std::function<void()> {
    std::vector<float> classes(static_cast<size_t>(N));
    for (int64_t n = 0; n < N; ++n) classes[size_t(n)] = float((n * 37) % C);
    Tensor logits = ctx.from({N, C}, filled(N * C, 0)), targets = ctx.from({N}, classes);
    Tensor loss = ctx.zeros({1}), dlogits = ctx.zeros({N, C});
    return [&ctx, logits, targets, loss, dlogits]() mutable {
      softmax_xent(ctx, logits, targets, 1.0f, loss, 0, &dlogits);
    };
  };
  return c;
}

Case token_sample_case(int64_t B, int64_t N, int64_t D, int64_t top_k) {
  Case c;
  c.name = "token_sample";
  c.shape = std::to_string(B) + "x" + std::to_string(N) + " D=" + std::to_string(D) +
            " top_k=" + std::to_string(top_k);
  c.flops = (top_k > 0 ? 24.0 : 0.0) * B * N + 10.0 * B * N;  // the top k's radix select
  c.bytes = 4.0 * (B * N + 2 * B * D + B);  // the logits, one row copied, the indices
  c.setup = [=](Context& ctx) -> std::function<void()> {
    std::vector<RngStream> items;
    for (int64_t b = 0; b < B; ++b) items.push_back({1, uint32_t(b)});
    Tensor logits = ctx.from({B, N}, filled(B * N, 0)), keys = philox_keys(ctx, items);
    Tensor table = ctx.from({N, D}, filled(N * D, 0.1f)), indices = ctx.zeros({B}),
           rows = ctx.zeros({B, D});
    return [&ctx, logits, keys, table, indices, rows, top_k, frame = uint32_t(0)]() mutable {
      token_sample(ctx, logits, keys, table, frame++, 1.0f, top_k, indices, rows);
    };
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

constexpr GemmVariant kRegister16x4{GemmFamily::register_tiles, false, 16, 4};
constexpr GemmVariant kTiled{GemmFamily::shared_tiles, false, 16, 4};
Force set_gemm(GemmVariant g) {
  return [g](KernelVariants& v) { v.gemm = g; };
}

}  // namespace

std::vector<Case> kernel_cases() {
  return {
      gemm_case("gemm", 1024, 1024, 1024),
      gemm_case("gemm", 256, 3072, 2286),      // the GRU input projection over 256 frames
      gemm_case("gemv", 1, 3072, 1024, true),  // one GRU recurrent step at batch 1
      gemv_packed_case("gemv_f16", 1, 3072, 1024, WeightFormat::f16),
      gemv_packed_case("gemv_q8", 1, 3072, 1024, WeightFormat::q8),
      // both GEMM variants, whatever the device's default (kernels/gemm.hpp)
      // the variants the tuner replaced, whatever the device runs: the register kernel with
      // storage loads at 16 x 4 (the default before texels and tuning), the shared-memory tiles
      gemm_case("gemv_storage", 1, 3072, 1024, true,
                [](KernelVariants& v) { v.gemv_for(WeightFormat::f32, 1).texels = false; }),
      gemm_case("gemm_16x4", 1024, 1024, 1024, false, set_gemm(kRegister16x4)),
      gemm_case("gemm_tiled", 1024, 1024, 1024, false, set_gemm(kTiled)),
      gemm_case("gemm_16x4", 256, 3072, 2286, false, set_gemm(kRegister16x4)),
      gemm_case("gemm_tiled", 256, 3072, 2286, false, set_gemm(kTiled)),
      conv1d_case(64, 31, 512),
      attention_case(4, 64, 256),
      attention_gemm_case(4, 64, 256),
      vq_case(4096, 512, 256),
      mdn_nll_case(1024, 4, 1140),
      mdn_sample_case(64, 4, 1140),
      softmax_xent_case(256, 512),
      token_sample_case(64, 512, 64, 0),
      token_sample_case(64, 512, 64, 16),
      copy_case(8 << 20),
      dispatch_case(),
  };
}

}  // namespace casg::bench
