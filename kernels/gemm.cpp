#include "kernels/gemm.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <string>

#include "core/error.hpp"
#include "core/narrow.hpp"
#include "kernels/parallel.hpp"
#include "kernels/tuner.hpp"
#include "runtime/kernel.hpp"

namespace casg {
namespace {

using RowMajor = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Map = Eigen::Map<RowMajor, Eigen::Unaligned, Eigen::OuterStride<>>;
using ConstMap = Eigen::Map<const RowMajor, Eigen::Unaligned, Eigen::OuterStride<>>;

struct GemmPush {
  uint32_t M, N, K;
  uint32_t a_off, b_off, bias_off, c_off;
  uint32_t has_bias;
  float alpha, beta;
  uint32_t act;
  uint32_t ldc, lda, ldb;
  uint32_t a_batch, b_batch, c_batch;
};

// llvmpipe silently ends a shader's loops after 65535 iterations in all (its loop limiter), so
// long products run as K slices accumulated with beta = 1.
constexpr int64_t kMaxSliceK = 16384;

// Which shader computes this product (shaders/CMakeLists.txt lists them), with which
// specialisation constants, and the block of C one workgroup computes: tile_m rows x tile_n
// columns, or tile_n outputs for gemv.
struct KernelChoice {
  std::string name;
  std::vector<uint32_t> spec;
  uint32_t tile_m, tile_n;
  bool gemv;  // a 1-D grid over N
};

// gemm_tiled.comp's 64 x 64 tile.
constexpr uint32_t kTiledTile = 64;

// b_texels: B's buffer can be read as texels on this device.
KernelChoice choose_kernel(const GemmArgs& g, const KernelVariants& v, uint32_t sg, bool b_texels) {
  // Where every product of a batch starts: a multiple of 4 when the offset and the stride are.
  const bool a4 = g.a_offset % 4 == 0 && g.a_stride % 4 == 0,
             b4 = g.b_offset % 4 == 0 && g.b_stride % 4 == 0;
  const bool vec4_k = g.K % 4 == 0 && a4 && b4;
  // few rows against a [N,K] matrix: streamed rows
  if (g.trans_b && takes_gemv_path(g.M) && vec4_k) {
    const GemvVariant& gv = v.gemv_for(WeightFormat::f32, g.M);
    const bool texels = gv.texels && b_texels;
    const std::string rows = std::to_string(kGemvBuckets[size_t(gemv_bucket(g.M))]);
    return {(texels ? "gemv_texels_m" : "gemv_m") + rows, {sg, gv.rows}, 1, gv.rows, true};
  }
  if (v.gemm.family == GemmFamily::shared_tiles) {
    const char* name = g.trans_a ? "gemm_tiled_ta" : g.trans_b ? "gemm_tiled_tb" : "gemm_tiled";
    return {name, {}, kTiledTile, kTiledTile, false};
  }
  // gemm.comp: 16 rows x 8 floats per lane for the layouts of gradients, the variant's tile of
  // vec4s for the forward products.
  if (g.trans_b) return {"gemm_tb", {sg}, 16, sg * 8, false};
  const bool vec4_n = g.N % 4 == 0 && b4;
  if (g.trans_a)  // weight gradients dW = dYᵀX
    return vec4_n ? KernelChoice{"gemm_ta_v4", {sg}, 16, sg * 16, false}
                  : KernelChoice{"gemm_ta", {sg}, 16, sg * 8, false};
  if (!vec4_n) return {"gemm", {sg}, 16, sg * 8, false};
  const GemmVariant& gv = v.gemm;
  return {gv.texels && b_texels ? "gemm_v4_texels" : "gemm_v4",
          {sg, gv.rows, gv.groups},
          gv.rows,
          sg * gv.groups * 4,
          false};
}

// Rows [m0, m0 + mb) x columns [n0, n0 + nb) of C, whole: beta·C + bias, then the product
// accumulated straight into C (a temporary [M,N] would cost an allocation and another pass),
// then the activation. A is [M,K] (or [K,M] with trans_a), B [K,N] (or [N,K] with trans_b), both
// row-major; the block's rows of op(A) and columns of op(B) are maps at an offset.
void gemm_block_cpu(const float* a, const float* b, const float* bias, float* c, const GemmArgs& g,
                    int64_t m0, int64_t mb, int64_t n0, int64_t nb) {
  using Stride = Eigen::OuterStride<>;
  const int64_t ldc = g.ldc ? g.ldc : g.N;
  Map C(c + g.c_offset + m0 * ldc + n0, mb, nb, Stride(ldc));
  if (g.beta == 0.0f)
    C.setZero();
  else if (g.beta != 1.0f)
    C *= g.beta;
  if (bias) C.rowwise() += Eigen::Map<const Eigen::RowVectorXf>(bias + n0, nb);
  if (g.K > 0) {
    const float* a0 = a + g.a_offset + (g.trans_a ? m0 : m0 * g.K);
    const float* b0 = b + g.b_offset + (g.trans_b ? n0 * g.K : n0);
    const ConstMap A(a0, g.trans_a ? g.K : mb, g.trans_a ? mb : g.K, Stride(g.trans_a ? g.M : g.K));
    const ConstMap B(b0, g.trans_b ? nb : g.K, g.trans_b ? g.K : nb, Stride(g.trans_b ? g.K : g.N));
    if (g.trans_a && g.trans_b)
      C.noalias() += g.alpha * (A.transpose() * B.transpose());
    else if (g.trans_a)
      C.noalias() += g.alpha * (A.transpose() * B);
    else if (g.trans_b)
      C.noalias() += g.alpha * (A * B.transpose());
    else
      C.noalias() += g.alpha * (A * B);
  }
  if (g.act != Activation::none)
    C = C.unaryExpr([act = g.act](float v) { return activate_cpu(v, act); });
}

// Products below this many multiply-adds stay on the calling thread: waking the others costs
// more than they would save.
constexpr double kMinParallelWork = 1 << 20;
// A few blocks per thread, so a helper that starts late still takes its share.
constexpr int64_t kBlocksPerThread = 2;

}  // namespace

// The threads (kernels/parallel.hpp) split C along its longer side into independent blocks,
// one single-threaded Eigen GEMM each (the build has no OpenMP, so Eigen never threads itself:
// its threads wait for each other in spin loops inside every product, which stalled whenever
// the OS took one of them off a core; with another process on this 2-core machine a casg-base
// training step went from 10 to 48 s). The split depends only on the shape and the thread
// count, and a block's result not on which thread computes it, so products are deterministic.
void gemm_cpu(const float* a, const float* b, const float* bias, float* c, const GemmArgs& g) {
  if (g.M == 0 || g.N == 0) return;
  if (g.batch > 1) {  // each product as if alone
    for (int64_t z = 0; z < g.batch; ++z) {
      GemmArgs one = g;
      one.batch = 1;
      one.a_offset += z * g.a_stride;
      one.b_offset += z * g.b_stride;
      one.c_offset += z * g.c_stride;
      gemm_cpu(a, b, bias, c, one);
    }
    return;
  }
  const bool split_rows = g.M > g.N;
  const int64_t len = split_rows ? g.M : g.N;
  const double work = double(g.M) * double(g.N) * double(g.K);
  const int64_t target = work < kMinParallelWork ? 1 : kBlocksPerThread * cpu_threads();
  // Blocks of whole 48-float strips: Eigen's micro-kernel height with AVX-512 (3 vectors).
  const int64_t chunk = (((len + target - 1) / target) + 47) / 48 * 48;
  parallel_for((len + chunk - 1) / chunk, [&](int64_t p) {
    const int64_t s = p * chunk, n = std::min(chunk, len - s);
    if (split_rows)
      gemm_block_cpu(a, b, bias, c, g, s, n, 0, g.N);
    else
      gemm_block_cpu(a, b, bias, c, g, 0, g.M, s, n);
  });
}

void gemm(Context& ctx, const Tensor& a, const Tensor& b, const Tensor& bias, Tensor& c,
          const GemmArgs& g) {
  if (ctx.is_cpu()) return gemm(ctx, a, b, bias, c, g, KernelVariants{});
  gemm(ctx, a, b, bias, c, g, device_variants(ctx));
}

void gemm(Context& ctx, const Tensor& a, const Tensor& b, const Tensor& bias, Tensor& c,
          const GemmArgs& g, const KernelVariants& variants) {
  check(!(g.trans_a && g.trans_b), "gemm: trans_a and trans_b together are not supported");
  check(g.batch >= 1 && g.a_stride >= 0 && g.b_stride >= 0 && g.c_stride >= 0,
        "gemm: a batch of at least one product, strides not negative");
  const int64_t ldc = g.ldc ? g.ldc : g.N;
  check(ldc >= g.N, "gemm: ldc smaller than N");
  // The last product's extents (strides are not negative, so it reaches furthest).
  const int64_t last = g.batch - 1;
  check(g.a_offset + last * g.a_stride + g.M * g.K <= a.numel(), [&] {
    return "gemm: A has " + std::to_string(a.numel()) + " elements, needs " +
           std::to_string(g.a_offset + last * g.a_stride + g.M * g.K);
  });
  check(g.b_offset + last * g.b_stride + g.K * g.N <= b.numel(), [&] {
    return "gemm: B has " + std::to_string(b.numel()) + " elements, needs " +
           std::to_string(g.b_offset + last * g.b_stride + g.K * g.N);
  });
  check(g.M == 0 || g.c_offset + last * g.c_stride + (g.M - 1) * ldc + g.N <= c.numel(), [&] {
    return "gemm: C has " + std::to_string(c.numel()) + " elements, too few for " +
           std::to_string(g.M) + "x" + std::to_string(g.N);
  });
  check(bias.empty() || bias.numel() == g.N, [&] {
    return "gemm: bias has " + std::to_string(bias.numel()) + " elements, expected " +
           std::to_string(g.N);
  });
  if (ctx.is_cpu()) {
    gemm_cpu(a.data(), b.data(), bias.empty() ? nullptr : bias.data(), c.data(), g);
    return;
  }
  if (g.M == 0 || g.N == 0) return;
  vk::Device& device = ctx.device();
  check(variants.gemm.family != GemmFamily::shared_tiles ||
            device.info().max_workgroup_invocations >= kTiledGemmInvocations,
        [&] {
          return "gemm: the tiled variant needs " + std::to_string(kTiledGemmInvocations) +
                 " invocations per workgroup, " + device.info().name + " allows " +
                 std::to_string(device.info().max_workgroup_invocations);
        });
  const uint32_t sg = device.subgroup_lanes();
  const KernelChoice kc = choose_kernel(g, variants, sg, !device.texel_problem(b.buffer()));
  vk::Kernel& kernel = device.kernel(kc.name, kc.spec);
  const vk::Buffer& bias_buf = bias.empty() ? ctx.dummy() : bias.buffer();
  const auto blocks = [](int64_t n, uint32_t tile, const char* what) {
    return to_u32((n + tile - 1) / tile, what);
  };
  const vk::Groups groups = kc.gemv ? vk::Groups{blocks(g.N, kc.tile_n, "gemm: column blocks"), 1,
                                                 to_u32(g.batch, "gemm: batch")}
                                    : vk::Groups{blocks(g.M, kc.tile_m, "gemm: row blocks"),
                                                 blocks(g.N, kc.tile_n, "gemm: column blocks"),
                                                 to_u32(g.batch, "gemm: batch")};
  const int64_t slice = kc.gemv ? std::max<int64_t>(g.K, 1) : kMaxSliceK;
  for (int64_t k0 = 0; k0 < std::max<int64_t>(g.K, 1); k0 += slice) {
    const int64_t kn = std::min(slice, g.K - k0);
    const bool first = k0 == 0, last = k0 + slice >= g.K;
    // The slice's start: column k0 of A (row k0 with trans_a), row k0 of B (column with trans_b).
    const int64_t a_off = g.a_offset + (g.trans_a ? k0 * g.M : k0);
    const int64_t b_off = g.b_offset + (g.trans_b ? k0 : k0 * g.N);
    const float beta = first ? g.beta : 1.0f;
    GemmPush push{to_u32(g.M, "gemm: M"),
                  to_u32(g.N, "gemm: N"),
                  to_u32(kn, "gemm: K"),
                  to_u32(a_off, "gemm: a_offset"),
                  to_u32(b_off, "gemm: b_offset"),
                  0,
                  to_u32(g.c_offset, "gemm: c_offset"),
                  first && !bias.empty() ? 1u : 0u,
                  g.alpha,
                  beta,
                  last ? static_cast<uint32_t>(g.act) : 0u,
                  to_u32(ldc, "gemm: ldc"),
                  to_u32(g.K, "gemm: lda"),
                  to_u32(g.K, "gemm: ldb"),
                  to_u32(g.a_stride, "gemm: a_stride"),
                  to_u32(g.b_stride, "gemm: b_stride"),
                  to_u32(g.c_stride, "gemm: c_stride")};
    const vk::Work work{2.0 * g.batch * g.M * g.N * kn,
                        4.0 * g.batch * (g.M * kn + kn * g.N + g.M * g.N * (beta != 0 ? 2 : 1))};
    ctx.sequence().dispatch(kernel,
                            {vk::in(a.buffer()), vk::in(b.buffer()), vk::in(bias_buf),
                             beta != 0 ? vk::inout(c.buffer()) : vk::out(c.buffer())},
                            push, groups, work);
  }
}

}  // namespace casg
