#include "kernels/attention_backward.hpp"

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <tuple>

#include "core/error.hpp"
#include "core/narrow.hpp"
#include "kernels/linear.hpp"
#include "kernels/parallel.hpp"
#include "runtime/kernel.hpp"

namespace casg {
namespace {

using RowMajor = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using ConstMap = Eigen::Map<const RowMajor, Eigen::Unaligned, Eigen::OuterStride<>>;
using Map = Eigen::Map<RowMajor, Eigen::Unaligned, Eigen::OuterStride<>>;

constexpr int64_t kMaxT = 1024;
constexpr uint32_t kHasBias = 1, kCausal = 2, kWriteO = 4;

struct BwdPush {
  uint32_t Tq, Tk, dim, heads, mode, flags;
  uint32_t q[3], k[3], v[3], dO[3], dq[3], dk[3], dv[3], o[3];
  float scale;
};
static_assert(sizeof(BwdPush) <= 128, "push constants exceed 128 bytes");

// Rows of one operand inside a tensor: element (b, t, col) at off + b*bs + t*rs + col.
struct Rows {
  const Tensor* t = nullptr;
  int64_t off = 0, rs = 0, bs = 0;
};

struct Dims {
  int64_t B, Tq, Tk, heads, dim;
};

// CPU reference per (batch, head), Eigen GEMMs. dq/dk/dv/o entries with t == nullptr are skipped.
// The threads take heads (each sums its dbias over the batch in order, so nothing is shared).
void backward_cpu(const Dims& D, const Rows& Q, const Rows& K, const Rows& V, const Rows& dO,
                  const Rows& dQ, const Rows& dK, const Rows& dV, const Rows& O, const float* bias,
                  bool causal, float scale, float* dbias) {
  auto cmap = [&](const Rows& r, int64_t b, int64_t h, int64_t T) {
    return ConstMap(r.t->data() + r.off + b * r.bs + h * D.dim, T, D.dim,
                    Eigen::OuterStride<>(r.rs));
  };
  auto map = [&](const Rows& r, int64_t b, int64_t h, int64_t T) {
    return Map(const_cast<Tensor*>(r.t)->data() + r.off + b * r.bs + h * D.dim, T, D.dim,
               Eigen::OuterStride<>(r.rs));
  };
  parallel_for(D.heads, [&](int64_t h) {
    RowMajor S(D.Tq, D.Tk), dP(D.Tq, D.Tk);
    for (int64_t b = 0; b < D.B; ++b) {
      auto Qm = cmap(Q, b, h, D.Tq), Km = cmap(K, b, h, D.Tk), Vm = cmap(V, b, h, D.Tk);
      auto dOm = cmap(dO, b, h, D.Tq);
      S.noalias() = (Qm * scale) * Km.transpose();
      for (int64_t i = 0; i < D.Tq; ++i) {
        float mx = -std::numeric_limits<float>::infinity();
        for (int64_t j = 0; j < D.Tk; ++j) {
          float s = S(i, j);
          if (bias) s += bias[(h * D.Tq + i) * D.Tk + j];
          if (causal && j > i) s = -std::numeric_limits<float>::infinity();
          S(i, j) = s;
          mx = std::max(mx, s);
        }
        double sum = 0;
        for (int64_t j = 0; j < D.Tk; ++j) {
          const float e = std::isinf(S(i, j)) ? 0.0f : std::exp(S(i, j) - mx);
          S(i, j) = e;
          sum += e;
        }
        S.row(i) *= sum > 0 ? float(1.0 / sum) : 0.0f;
      }
      // S now holds P.
      if (O.t) map(O, b, h, D.Tq).noalias() = S * Vm;
      if (dV.t) map(dV, b, h, D.Tk).noalias() = S.transpose() * dOm;
      dP.noalias() = dOm * Vm.transpose();
      for (int64_t i = 0; i < D.Tq; ++i) {
        double c = 0;
        for (int64_t j = 0; j < D.Tk; ++j) c += double(S(i, j)) * dP(i, j);
        for (int64_t j = 0; j < D.Tk; ++j) dP(i, j) = S(i, j) * (dP(i, j) - float(c));
      }
      // dP now holds dS.
      if (dQ.t) map(dQ, b, h, D.Tq).noalias() = (dP * Km) * scale;
      if (dK.t) map(dK, b, h, D.Tk).noalias() = (dP.transpose() * Qm) * scale;
      if (dbias)
        for (int64_t i = 0; i < D.Tq; ++i)
          for (int64_t j = 0; j < D.Tk; ++j) dbias[(h * D.Tq + i) * D.Tk + j] += dP(i, j);
    }
  });
}

void backward_rows(Context& ctx, const Dims& D, const Rows& Q, const Rows& K, const Rows& V,
                   const Rows& dO, const Rows& dQ, const Rows& dK, const Rows& dV, const Rows& O,
                   const Tensor& bias, bool causal, float scale, Tensor* dbias) {
  if (scale <= 0.0f) scale = 1.0f / std::sqrt(float(D.dim));
  if (!bias.empty()) expect_shape("attention_backward", "bias", bias, {D.heads, D.Tq, D.Tk});
  if (dbias) {
    check(!bias.empty(), "attention_backward: dbias needs the bias");
    expect_shape("attention_backward", "dbias", *dbias, {D.heads, D.Tq, D.Tk});
  }
  if (D.B == 0 || D.Tq == 0 || D.Tk == 0 || D.dim == 0) return;
  if (ctx.is_cpu()) {
    backward_cpu(D, Q, K, V, dO, dQ, dK, dV, O, bias.empty() ? nullptr : bias.data(), causal, scale,
                 dbias ? dbias->data() : nullptr);
    return;
  }
  check(D.Tq <= kMaxT && D.Tk <= kMaxT,
        "attention_backward: Tq and Tk must be <= 1024 on Vulkan, got " + std::to_string(D.Tq) +
            " and " + std::to_string(D.Tk));
  check(D.B < (1 << 23), "attention_backward: batch too large");
  const int64_t scratch = D.B * D.heads * D.Tq * D.Tk;
  Tensor P = ctx.zeros({scratch}), dS = ctx.zeros({scratch});
  const vk::Buffer& dummy = ctx.dummy();
  auto pack = [](const Rows& r, uint32_t* o) {
    o[0] = to_u32(r.off, "attention_backward: offset");
    o[1] = to_u32(r.rs, "attention_backward: row stride");
    o[2] = to_u32(r.bs, "attention_backward: batch stride");
  };
  BwdPush push{};
  push.Tq = to_u32(D.Tq, "attention_backward: Tq");
  push.Tk = to_u32(D.Tk, "attention_backward: Tk");
  push.dim = to_u32(D.dim, "attention_backward: dim");
  push.heads = to_u32(D.heads, "attention_backward: heads");
  push.flags = (bias.empty() ? 0 : kHasBias) | (causal ? kCausal : 0) | (O.t ? kWriteO : 0) |
               (to_u32(D.B, "attention_backward: B") << 8);
  push.scale = scale;
  pack(Q, push.q);
  pack(K, push.k);
  pack(V, push.v);
  pack(dO, push.dO);
  if (dQ.t) pack(dQ, push.dq);
  if (dK.t) pack(dK, push.dk);
  if (dV.t) pack(dV, push.dv);
  if (O.t) pack(O, push.o);
  auto in = [&](const Rows& r) { return vk::in(r.t ? r.t->buffer() : dummy); };
  auto out = [&](const Rows& r) { return r.t ? vk::out(r.t->buffer()) : vk::unused(dummy); };
  const vk::Buffer& bias_buf = bias.empty() ? dummy : bias.buffer();
  vk::Kernel& kernel = ctx.device().kernel("attention_backward");
  const double pairs = double(D.B) * D.heads * D.Tq * D.Tk;
  // A scratch dQ when not wanted: mode 0 always writes it.
  Tensor dq_scratch;
  Rows dQw = dQ;
  if (!dQ.t) {
    dq_scratch = ctx.zeros({D.B, D.Tq, D.heads * D.dim});
    dQw = {&dq_scratch, 0, D.heads * D.dim, D.Tq * D.heads * D.dim};
    pack(dQw, push.dq);
  }
  push.mode = 0;
  ctx.sequence().dispatch(
      kernel,
      {in(Q), in(K), in(V), vk::in(bias_buf), in(dO), vk::out(P.buffer()), vk::out(dS.buffer()),
       out(dQw), vk::unused(dummy), vk::unused(dummy), vk::unused(dummy), out(O)},
      push,
      {to_u32(D.Tq, "attention_backward: Tq"), to_u32(D.heads, "attention_backward: heads"),
       to_u32(D.B, "attention_backward: B")},
      {pairs * D.dim * (O.t ? 8.0 : 6.0), 4.0 * pairs * 2});
  if (dK.t || dV.t) {
    Tensor dk_scratch, dv_scratch;
    Rows dKw = dK, dVw = dV;
    for (auto [want, scr, rows, slot] :
         {std::tuple<const Rows*, Tensor*, Rows*, uint32_t*>{&dK, &dk_scratch, &dKw, push.dk},
          {&dV, &dv_scratch, &dVw, push.dv}})
      if (!want->t) {
        *scr = ctx.zeros({D.B, D.Tk, D.heads * D.dim});
        *rows = {scr, 0, D.heads * D.dim, D.Tk * D.heads * D.dim};
        pack(*rows, slot);
      }
    push.mode = 1;
    ctx.sequence().dispatch(
        kernel,
        {in(Q), vk::unused(dummy), vk::unused(dummy), vk::unused(dummy), in(dO),
         vk::mode_read(P.buffer()), vk::mode_read(dS.buffer()), vk::unused(dummy), out(dKw),
         out(dVw), vk::unused(dummy), vk::unused(dummy)},
        push,
        {to_u32(D.Tk, "attention_backward: Tk"), to_u32(D.heads, "attention_backward: heads"),
         to_u32(D.B, "attention_backward: B")},
        {pairs * D.dim * 4.0, 4.0 * pairs * 2});
  }
  if (dbias) {
    push.mode = 2;
    const int64_t n = D.heads * D.Tq * D.Tk, groups = (n + 63) / 64;
    const uint32_t gx = to_u32(std::min<int64_t>(groups, 65535), "attention_backward: workgroups"),
                   gy = to_u32((groups + gx - 1) / gx, "attention_backward: workgroup rows");
    ctx.sequence().dispatch(
        kernel,
        {vk::unused(dummy), vk::unused(dummy), vk::unused(dummy), vk::unused(dummy),
         vk::unused(dummy), vk::unused(dummy), vk::mode_read(dS.buffer()), vk::unused(dummy),
         vk::unused(dummy), vk::unused(dummy), vk::inout(dbias->buffer()), vk::unused(dummy)},
        push, {gx, gy, 1}, {pairs, 4.0 * (pairs + 2.0 * n)});
  }
}

}  // namespace

void attention_backward(Context& ctx, const Tensor& q, const Tensor& k, const Tensor& v,
                        int64_t heads, const Tensor& bias, bool causal, const Tensor& dout,
                        Tensor* dq, Tensor* dk, Tensor* dv, Tensor* dbias, float scale) {
  check(heads > 0, "attention_backward: heads must be positive");
  check(q.rank() == 3 && q.dim(2) % heads == 0,
        "attention_backward: q has shape " + shape_str(q.shape()) +
            ", expected [B, Tq, heads*dim] with " + std::to_string(heads) + " heads");
  const int64_t B = q.dim(0), Tq = q.dim(1), E = q.dim(2), dim = E / heads;
  check(k.rank() == 3 && k.dim(0) == B && k.dim(2) == E,
        "attention_backward: k has shape " + shape_str(k.shape()));
  const int64_t Tk = k.dim(1);
  expect_shape("attention_backward", "v", v, {B, Tk, E});
  expect_shape("attention_backward", "dout", dout, {B, Tq, E});
  if (dq) expect_shape("attention_backward", "dq", *dq, {B, Tq, E});
  if (dk) expect_shape("attention_backward", "dk", *dk, {B, Tk, E});
  if (dv) expect_shape("attention_backward", "dv", *dv, {B, Tk, E});
  auto rows = [&](const Tensor* t, int64_t T) { return t ? Rows{t, 0, E, T * E} : Rows{}; };
  backward_rows(ctx, {B, Tq, Tk, heads, dim}, rows(&q, Tq), rows(&k, Tk), rows(&v, Tk),
                rows(&dout, Tq), rows(dq, Tq), rows(dk, Tk), rows(dv, Tk), Rows{}, bias, causal,
                scale, dbias);
}

AttentionGrads attention_grads(Context& ctx, const AttentionWeights& w) {
  const int64_t E = w.embed;
  return {ctx.zeros({E, 3 * E}), ctx.zeros({3 * E}), ctx.zeros({E, E}), ctx.zeros({E})};
}

void attention_block_backward(Context& ctx, const Tensor& x, const AttentionWeights& w,
                              int64_t heads, const Tensor& bias, bool causal, const Tensor& dout,
                              Tensor* dx, AttentionGrads& grads, Tensor* dbias) {
  const int64_t E = w.embed;
  check(heads > 0 && E % heads == 0, "attention_block_backward: embed " + std::to_string(E) +
                                         " is not divisible by " + std::to_string(heads) +
                                         " heads");
  check(x.rank() == 3 && x.dim(2) == E, "attention_block_backward: x has shape " +
                                            shape_str(x.shape()) + ", expected [B, T, " +
                                            std::to_string(E) + "]");
  const int64_t B = x.dim(0), T = x.dim(1);
  expect_shape("attention_block_backward", "dout", dout, {B, T, E});
  if (dx) expect_shape("attention_block_backward", "dx", *dx, {B, T, E});
  expect_shape("attention_block_backward", "grad in_w_t", grads.in_w_t, {E, 3 * E});
  expect_shape("attention_block_backward", "grad out_w_t", grads.out_w_t, {E, E});
  Tensor qkv = ctx.zeros({B, T, 3 * E}), o = ctx.zeros({B, T, E}), d_o = ctx.zeros({B, T, E});
  Tensor dqkv = ctx.zeros({B, T, 3 * E});
  linear_forward(ctx, x, w.in_proj, qkv);
  linear_backward(ctx, dout, o, w.out_proj, &d_o, nullptr, nullptr);  // d(o) = dout · W_out
  const int64_t E3 = 3 * E, bs = T * E3;
  const Rows q{&qkv, 0, E3, bs}, k{&qkv, E, E3, bs}, v{&qkv, 2 * E, E3, bs};
  const Rows dq{&dqkv, 0, E3, bs}, dk{&dqkv, E, E3, bs}, dv{&dqkv, 2 * E, E3, bs};
  backward_rows(ctx, {B, T, T, heads, E / heads}, q, k, v, {&d_o, 0, E, T * E}, dq, dk, dv,
                {&o, 0, E, T * E}, bias, causal, 0.0f, dbias);
  linear_backward(ctx, dout, o, w.out_proj, nullptr, &grads.out_w_t, &grads.out_b);
  linear_backward(ctx, dqkv, x, w.in_proj, dx, &grads.in_w_t, &grads.in_b);
}

}  // namespace casg
