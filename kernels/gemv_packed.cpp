#include "kernels/gemv_packed.hpp"

#include <Eigen/Core>
#include <cstring>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "core/narrow.hpp"
#include "kernels/parallel.hpp"
#include "kernels/tuner.hpp"
#include "runtime/kernel.hpp"

namespace casg {
namespace {

struct GemvPackedPush {
  uint32_t M, N, K;
  uint32_t a_off, c_off, ldc;
  uint32_t has_bias;
  float alpha, beta;
  uint32_t act;
};

// The CPU reference: each weight row dequantised exactly as the shader does (dequantize_row),
// then dotted with A's rows in fp32. Output rows are split among the threads.
void gemv_packed_cpu(const Tensor& a, const PackedMatrix& w, const Tensor& bias, Tensor& c,
                     const GemmArgs& g, int64_t ldc) {
  const int64_t wpr = words_per_row(w.format, w.cols), spr = padded_cols(w.cols) / kQ8Block;
  const float* x = a.data() + g.a_offset;
  float* y = c.data() + g.c_offset;
  constexpr int64_t kRowsPerTask = 64;
  parallel_for((g.N + kRowsPerTask - 1) / kRowsPerTask, [&](int64_t task) {
    // Per thread, kept between calls: a generation's frame loop runs this for every layer.
    thread_local std::vector<uint32_t> words;
    thread_local std::vector<float> row;
    words.resize(static_cast<size_t>(wpr));
    row.resize(static_cast<size_t>(g.K));
    const int64_t end = std::min(g.N, (task + 1) * kRowsPerTask);
    for (int64_t n = task * kRowsPerTask; n < end; ++n) {
      std::memcpy(words.data(), w.words.data() + n * wpr, words.size() * sizeof(uint32_t));
      dequantize_row(w.format, w.cols, words.data(),
                     w.scales.empty() ? nullptr : w.scales.data() + n * spr, row.data());
      const Eigen::Map<const Eigen::VectorXf> wn(row.data(), g.K);
      for (int64_t m = 0; m < g.M; ++m) {
        float v = g.alpha * Eigen::Map<const Eigen::VectorXf>(x + m * g.K, g.K).dot(wn);
        if (!bias.empty()) v += bias.data()[n];
        float& out = y[m * ldc + n];
        if (g.beta != 0.0f) v += g.beta * out;
        out = activate_cpu(v, g.act);
      }
    }
  });
}

}  // namespace

PackedMatrix pack_matrix(Context& ctx, const QuantizedMatrix& q) {
  check(q.format != WeightFormat::f32, "pack_matrix: f32 weights are not packed");
  PackedMatrix p{q.format, q.rows, q.cols, {}, {}};
  static_assert(sizeof(uint32_t) == sizeof(float));
  p.words = ctx.from({q.rows, words_per_row(q.format, q.cols)},
                     reinterpret_cast<const float*>(q.words.data()));  // copied as bytes
  if (q.format == WeightFormat::q8)
    p.scales = ctx.from({q.rows, padded_cols(q.cols) / kQ8Block}, q.scales);
  return p;
}

void gemv_packed(Context& ctx, const Tensor& a, const PackedMatrix& w, const Tensor& bias,
                 Tensor& c, const GemmArgs& g) {
  gemv_packed(ctx, a, w, bias, c, g, ctx.is_cpu() ? KernelVariants{} : device_variants(ctx));
}

void gemv_packed(Context& ctx, const Tensor& a, const PackedMatrix& w, const Tensor& bias,
                 Tensor& c, const GemmArgs& g, const KernelVariants& variants) {
  check(g.M >= 0, "gemv_packed: a negative row count");
  check(g.N == w.rows && g.K == w.cols, [&] {
    return "gemv_packed: a " + std::to_string(g.N) + "x" + std::to_string(g.K) + " product on a " +
           std::to_string(w.rows) + "x" + std::to_string(w.cols) + " weight";
  });
  check(!g.trans_a && !g.trans_b && g.b_offset == 0 && g.batch == 1,
        "gemv_packed: the weight is whole and [N,K]; no transposes, B offset or batch");
  check(g.a_offset % 4 == 0 && g.K % 4 == 0,
        "gemv_packed: A is read as vec4s: K and A's offset must be multiples of 4");
  const int64_t ldc = g.ldc ? g.ldc : g.N;
  check(ldc >= g.N, "gemv_packed: ldc smaller than N");
  check(g.a_offset + g.M * g.K <= a.numel(), [&] {
    return "gemv_packed: A has " + std::to_string(a.numel()) + " elements, needs " +
           std::to_string(g.a_offset + g.M * g.K);
  });
  check(g.M == 0 || g.c_offset + (g.M - 1) * ldc + g.N <= c.numel(), [&] {
    return "gemv_packed: C has " + std::to_string(c.numel()) + " elements, too few for " +
           std::to_string(g.M) + "x" + std::to_string(g.N);
  });
  check(bias.empty() || bias.numel() == g.N, [&] {
    return "gemv_packed: bias has " + std::to_string(bias.numel()) + " elements, not N";
  });
  if (g.M == 0 || g.N == 0) return;
  if (ctx.is_cpu()) return gemv_packed_cpu(a, w, bias, c, g, ldc);

  vk::Device& device = ctx.device();
  // Rows in blocks of at most 8 (the widest kernel), each block a row of workgroups.
  const int64_t block = std::min(g.M, kGemvBuckets.back());
  const GemvVariant& v = variants.gemv_for(w.format, block);
  const bool texels = v.texels && !device.texel_problem(w.words.buffer());
  const std::string name = std::string("gemv_") + weight_format_name(w.format) +
                           (texels ? "_texels_m" : "_m") +
                           std::to_string(kGemvBuckets[size_t(gemv_bucket(block))]);
  const uint32_t rows_per_group = v.rows;
  vk::Kernel& kernel = device.kernel(name, {device.subgroup_lanes(), rows_per_group});
  const GemvPackedPush push{to_u32(g.M, "gemv_packed: M"),
                            to_u32(g.N, "gemv_packed: N"),
                            to_u32(g.K, "gemv_packed: K"),
                            to_u32(g.a_offset, "gemv_packed: a_offset"),
                            to_u32(g.c_offset, "gemv_packed: c_offset"),
                            to_u32(ldc, "gemv_packed: ldc"),
                            bias.empty() ? 0u : 1u,
                            g.alpha,
                            g.beta,
                            static_cast<uint32_t>(g.act)};
  const vk::Work work{2.0 * g.M * g.N * g.K,
                      double(w.words.bytes() + (w.scales.empty() ? 0 : w.scales.bytes())) +
                          4.0 * (g.M * g.K + g.M * g.N * (g.beta != 0 ? 2 : 1))};
  const int64_t tm = kGemvBuckets[size_t(gemv_bucket(block))];
  const vk::Groups groups{to_u32((g.M + tm - 1) / tm, "gemv_packed: M"),
                          to_u32((g.N + rows_per_group - 1) / rows_per_group, "gemv_packed: N"), 1};
  ctx.sequence().dispatch(kernel,
                          {vk::in(a.buffer()), vk::in(w.words.buffer()),
                           w.scales.empty() ? vk::unused(ctx.dummy()) : vk::in(w.scales.buffer()),
                           bias.empty() ? vk::unused(ctx.dummy()) : vk::in(bias.buffer()),
                           g.beta != 0 ? vk::inout(c.buffer()) : vk::out(c.buffer())},
                          push, groups, work);
}

}  // namespace casg
