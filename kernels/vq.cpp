#include "kernels/vq.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <cstring>
#include <vector>

#include "core/error.hpp"
#include "kernels/parallel.hpp"
#include "kernels/tuner.hpp"
#include "runtime/kernel.hpp"

namespace casg {
namespace {

using RowMajor = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using ConstMap = Eigen::Map<const RowMajor>;

struct VqPush {
  uint32_t N, K, D;
  uint32_t write_q;
};

// CPU reference: distances by Eigen GEMM in row blocks shared among the threads (the blocks
// depend on the sizes only), argmin with strict < (lowest index).
void vq_cpu(const float* x, const VqCodebook& cb, int64_t N, float* idx, float* quant) {
  const int64_t K = cb.K, D = cb.D;
  ConstMap C(cb.codes.data(), K, D);
  Eigen::Map<const Eigen::RowVectorXf> norms(cb.norms.data(), K);
  const int64_t block = std::clamp<int64_t>((int64_t(1) << 22) / K, 1, 256);
  parallel_for((N + block - 1) / block, [&](int64_t p) {
    const int64_t i0 = p * block, n = std::min(block, N - i0);
    RowMajor dist = ConstMap(x + i0 * D, n, D) * C.transpose();
    for (int64_t r = 0; r < n; ++r) {
      int64_t best = 0;
      float bd = 0;
      for (int64_t k = 0; k < K; ++k) {
        const float d = norms[k] - 2.0f * dist(r, k);
        if (k == 0 || d < bd) {
          bd = d;
          best = k;
        }
      }
      idx[i0 + r] = static_cast<float>(best);
      if (quant) std::memcpy(quant + (i0 + r) * D, cb.codes.data() + best * D, D * sizeof(float));
    }
  });
}

}  // namespace

VqCodebook pack_codebook(Context& ctx, const float* codes, int64_t K, int64_t D) {
  check(K > 0 && D > 0 && codes, "pack_codebook: needs K > 0 codes of D > 0 floats");
  check(K < (int64_t(1) << 24), "pack_codebook: K must be below 2^24 (indices are floats)");
  std::vector<float> t(static_cast<size_t>(K * D)), norms(static_cast<size_t>(K));
  for (int64_t k = 0; k < K; ++k) {
    float s = 0;
    for (int64_t d = 0; d < D; ++d) {
      const float c = codes[k * D + d];
      t[d * K + k] = c;
      s += c * c;
    }
    norms[k] = s;
  }
  VqCodebook cb;
  cb.K = K;
  cb.D = D;
  cb.codes = ctx.from({K, D}, codes);
  cb.codes_t = ctx.from({D, K}, t);
  cb.norms = ctx.from({K}, norms);
  return cb;
}

void vq_search(Context& ctx, const Tensor& x, const VqCodebook& cb, Tensor& indices,
               Tensor* quantized) {
  vq_search(ctx, x, cb, indices, quantized, ctx.is_cpu() ? TileVariant{} : device_variants(ctx).vq);
}

void vq_search(Context& ctx, const Tensor& x, const VqCodebook& cb, Tensor& indices,
               Tensor* quantized, const TileVariant& tile) {
  check(cb.K > 0, "vq_search: empty codebook (call pack_codebook)");
  check(x.rank() >= 1 && x.dim(-1) == cb.D, "vq_search: x has shape " + shape_str(x.shape()) +
                                                ", expected [..., " + std::to_string(cb.D) + "]");
  const int64_t N = x.numel() / cb.D;
  check(indices.numel() == N, "vq_search: indices has shape " + shape_str(indices.shape()) +
                                  ", expected " + std::to_string(N) + " elements");
  if (quantized)
    check(quantized->numel() == x.numel(), "vq_search: quantized has shape " +
                                               shape_str(quantized->shape()) + ", x " +
                                               shape_str(x.shape()));
  check(N * cb.D <= UINT32_MAX && cb.K * cb.D <= UINT32_MAX,
        "vq_search: too large for 32-bit indexing");
  if (N == 0) return;
  if (ctx.is_cpu()) {
    vq_cpu(x.data(), cb, N, indices.data(), quantized ? quantized->data() : nullptr);
    return;
  }
  const uint32_t sg = ctx.device().subgroup_lanes();
  const uint32_t tm = tile.rows, tn = tile.cols;
  vk::Kernel& kernel = ctx.device().kernel("vq_search", {sg, tm, tn});
  // lavapipe ends a shader's loops after 65535 back-edges in total (see shaders/vq_search.comp).
  // The tile loops, then the copy of each of the TM quantized rows, plus a margin.
  const int64_t d_steps = (cb.D + sg - 1) / sg;
  const int64_t iterations =
      (cb.K + sg * tn - 1) / (sg * tn) * (d_steps + 1) + tm * (d_steps + 1) + 8;
  check(ctx.device().info().type != "cpu" || iterations < 65535,
        "vq_search: K = " + std::to_string(cb.K) + " codes of D = " + std::to_string(cb.D) +
            " exceed the CPU Vulkan driver's loop limit (K*D up to about 16M fits)");
  const uint32_t groups = static_cast<uint32_t>((N + tm - 1) / tm);
  const uint32_t gx = std::min<uint32_t>(groups, 65535), gy = (groups + gx - 1) / gx;
  VqPush push{static_cast<uint32_t>(N), static_cast<uint32_t>(cb.K), static_cast<uint32_t>(cb.D),
              quantized ? 1u : 0u};
  const vk::Work work{2.0 * N * cb.K * cb.D, 4.0 * (N * cb.D * (quantized ? 2 : 1) +
                                                    double((N + tm - 1) / tm) * cb.K * cb.D)};
  ctx.sequence().dispatch(
      kernel,
      {vk::in(x.buffer()), vk::in(cb.codes_t.buffer()), vk::in(cb.norms.buffer()),
       vk::in(cb.codes.buffer()), vk::out(indices.buffer()),
       vk::out(quantized ? quantized->buffer() : ctx.dummy())},
      push, {gx, gy, 1}, work);
}

}  // namespace casg
