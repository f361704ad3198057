#include "kernels/attention.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.hpp"
#include "core/narrow.hpp"
#include "kernels/parallel.hpp"
#include "kernels/tuner.hpp"
#include "runtime/kernel.hpp"

namespace casg {
namespace {

using RowMajor = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using ConstMap = Eigen::Map<const RowMajor, Eigen::Unaligned, Eigen::OuterStride<>>;
using Map = Eigen::Map<RowMajor, Eigen::Unaligned, Eigen::OuterStride<>>;

// Where one operand's rows start, their row stride and their batch stride (Rows, as uints).
struct RowsPush {
  uint32_t off, rs, bs;
};

struct AttnPush {
  uint32_t Tq, Tk, dim;
  RowsPush q, k, v, o;
  float scale;
  uint32_t flags;
};

// Rows of one operand inside a tensor: element (b, t, col) at off + b*bs + t*rs + col.
struct Rows {
  const Tensor* t;
  int64_t off, rs, bs;
};

// CPU reference: per (batch, head) scores by Eigen GEMM, stable softmax, ·V; the (batch, head)
// pairs write disjoint output columns, so the threads take them in any order.
void attention_cpu(const float* q, const Rows& Q, const float* k, const Rows& K, const float* v,
                   const Rows& V, float* o, const Rows& O, int64_t B, int64_t Tq, int64_t Tk,
                   int64_t heads, int64_t dim, const float* bias, bool causal, float scale) {
  parallel_for(B * heads, [&](int64_t bh) {
    const int64_t b = bh / heads, h = bh % heads;
    RowMajor S(Tq, Tk);
    ConstMap Qm(q + Q.off + b * Q.bs + h * dim, Tq, dim, Eigen::OuterStride<>(Q.rs));
    ConstMap Km(k + K.off + b * K.bs + h * dim, Tk, dim, Eigen::OuterStride<>(K.rs));
    ConstMap Vm(v + V.off + b * V.bs + h * dim, Tk, dim, Eigen::OuterStride<>(V.rs));
    Map Om(o + O.off + b * O.bs + h * dim, Tq, dim, Eigen::OuterStride<>(O.rs));
    S.noalias() = (Qm * scale) * Km.transpose();
    for (int64_t i = 0; i < Tq; ++i) {
      float mx = -std::numeric_limits<float>::infinity();
      for (int64_t j = 0; j < Tk; ++j) {
        float s = S(i, j);
        if (bias) s += bias[(h * Tq + i) * Tk + j];
        if (causal && j > i) s = -std::numeric_limits<float>::infinity();
        S(i, j) = s;
        mx = std::max(mx, s);
      }
      float sum = 0;
      for (int64_t j = 0; j < Tk; ++j) {
        const float e =
            S(i, j) == -std::numeric_limits<float>::infinity() ? 0.0f : std::exp(S(i, j) - mx);
        S(i, j) = e;
        sum += e;
      }
      S.row(i) *= sum > 0 ? 1.0f / sum : 0.0f;
    }
    Om.noalias() = S * Vm;
  });
}

void attention_rows(Context& ctx, const Rows& Q, const Rows& K, const Rows& V, const Rows& O,
                    int64_t B, int64_t Tq, int64_t Tk, int64_t heads, int64_t dim,
                    const Tensor& bias, bool causal, float scale, const TileVariant& tile) {
  if (scale <= 0.0f) scale = 1.0f / std::sqrt(float(dim));
  if (!bias.empty()) expect_shape("attention", "bias", bias, {heads, Tq, Tk});
  if (B == 0 || Tq == 0 || heads == 0 || dim == 0) return;
  if (ctx.is_cpu()) {
    attention_cpu(Q.t->data(), Q, K.t->data(), K, V.t->data(), V, const_cast<Tensor*>(O.t)->data(),
                  O, B, Tq, Tk, heads, dim, bias.empty() ? nullptr : bias.data(), causal, scale);
    return;
  }
  const uint32_t sg = ctx.device().subgroup_lanes();
  const uint32_t dl = static_cast<uint32_t>((dim + sg - 1) / sg);
  // The query rows a workgroup: the tile's, fewer where their q and accumulator registers would
  // pass its budget.
  const uint32_t tq = std::max(1u, std::min(tile.rows, tile.cols / dl));
  vk::Kernel& kernel = ctx.device().kernel("attention", {sg, tq, dl});
  const auto rows = [](const Rows& r, const char* what) {
    return RowsPush{to_u32(r.off, what), to_u32(r.rs, what), to_u32(r.bs, what)};
  };
  AttnPush push{to_u32(Tq, "attention: Tq"),
                to_u32(Tk, "attention: Tk"),
                to_u32(dim, "attention: dim"),
                rows(Q, "attention: a Q offset or stride"),
                rows(K, "attention: a K offset or stride"),
                rows(V, "attention: a V offset or stride"),
                rows(O, "attention: an output offset or stride"),
                scale,
                (bias.empty() ? 0u : 1u) | (causal ? 2u : 0u)};
  const double pairs = double(B) * heads * Tq * Tk * (causal ? 0.5 : 1.0);
  const vk::Work work{4.0 * pairs * dim, 4.0 * B * heads * dim * (2.0 * Tq + 2.0 * Tk) +
                                             (bias.empty() ? 0 : 4.0 * pairs)};
  ctx.sequence().dispatch(
      kernel,
      {vk::in(Q.t->buffer()), vk::in(K.t->buffer()), vk::in(V.t->buffer()),
       vk::in(bias.empty() ? ctx.dummy() : bias.buffer()), vk::out(O.t->buffer())},
      push,
      {to_u32((Tq + tq - 1) / tq, "attention: query blocks"), to_u32(heads, "attention: heads"),
       to_u32(B, "attention: B")},
      work);
}

}  // namespace

void attention(Context& ctx, const Tensor& q, const Tensor& k, const Tensor& v, int64_t heads,
               const Tensor& bias, bool causal, Tensor& out, float scale) {
  attention(ctx, q, k, v, heads, bias, causal, out, scale,
            ctx.is_cpu() ? TileVariant{} : device_variants(ctx).attention);
}

void attention(Context& ctx, const Tensor& q, const Tensor& k, const Tensor& v, int64_t heads,
               const Tensor& bias, bool causal, Tensor& out, float scale, const TileVariant& tile) {
  check(heads > 0, "attention: heads must be positive");
  check(q.rank() == 3 && q.dim(2) % heads == 0, "attention: q has shape " + shape_str(q.shape()) +
                                                    ", expected [B, Tq, heads*dim] with " +
                                                    std::to_string(heads) + " heads");
  const int64_t B = q.dim(0), Tq = q.dim(1), E = q.dim(2), dim = E / heads;
  check(k.rank() == 3 && k.dim(0) == B && k.dim(2) == E,
        "attention: k has shape " + shape_str(k.shape()) + ", expected [" + std::to_string(B) +
            ", Tk, " + std::to_string(E) + "]");
  const int64_t Tk = k.dim(1);
  expect_shape("attention", "v", v, {B, Tk, E});
  expect_shape("attention", "out", out, {B, Tq, E});
  attention_rows(ctx, {&q, 0, E, Tq * E}, {&k, 0, E, Tk * E}, {&v, 0, E, Tk * E},
                 {&out, 0, E, Tq * E}, B, Tq, Tk, heads, dim, bias, causal, scale, tile);
}

AttentionWeights pack_attention(Context& ctx, const float* in_proj_w, const float* in_proj_b,
                                const float* out_w, const float* out_b, int64_t embed) {
  check(embed > 0 && in_proj_w && out_w, "pack_attention: needs embed > 0 and both weights");
  AttentionWeights w;
  w.embed = embed;
  w.in_proj = pack_linear(ctx, in_proj_w, in_proj_b, 3 * embed, embed);
  w.out_proj = pack_linear(ctx, out_w, out_b, embed, embed);
  return w;
}

void attention_block(Context& ctx, const Tensor& x, const AttentionWeights& w, int64_t heads,
                     const Tensor& bias, bool causal, Tensor& out) {
  const int64_t E = w.embed;
  check(heads > 0 && E % heads == 0, "attention_block: embed " + std::to_string(E) +
                                         " is not divisible by " + std::to_string(heads) +
                                         " heads");
  check(x.rank() == 3 && x.dim(2) == E, "attention_block: x has shape " + shape_str(x.shape()) +
                                            ", expected [B, T, " + std::to_string(E) + "]");
  const int64_t B = x.dim(0), T = x.dim(1);
  expect_shape("attention_block", "out", out, {B, T, E});
  if (!bias.empty()) expect_shape("attention_block", "bias", bias, {heads, T, T});
  Tensor qkv = ctx.empty({B, T, 3 * E}), o = ctx.empty({B, T, E});  // both written whole
  linear_forward(ctx, x, w.in_proj, qkv);
  attention_rows(ctx, {&qkv, 0, 3 * E, T * 3 * E}, {&qkv, E, 3 * E, T * 3 * E},
                 {&qkv, 2 * E, 3 * E, T * 3 * E}, {&o, 0, E, T * E}, B, T, T, heads, E / heads,
                 bias, causal, 0.0f, ctx.is_cpu() ? TileVariant{} : device_variants(ctx).attention);
  linear_forward(ctx, o, w.out_proj, out);
}

}  // namespace casg
