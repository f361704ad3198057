#include "kernels/gru_backward.hpp"

#include "core/error.hpp"
#include "core/narrow.hpp"
#include "kernels/gemm.hpp"
#include "runtime/kernel.hpp"

namespace casg {
namespace {

constexpr uint32_t kHasDh = 1, kHasH = 2, kWriteDh = 4;

struct GateBwdPush {
  uint32_t B, H;
  uint32_t do_off, dhi_off, g_off, hp_off, dxp_off, dgh_off, dho_off;
  uint32_t flags;
};

// A tensor and an element offset; t == nullptr means absent.
struct At {
  const Tensor* t = nullptr;
  int64_t off = 0;
};

struct GateBwdIo {
  At dout, dh_in, gates, h_prev;
  Tensor* dxp;
  int64_t dxp_off;
  Tensor* dgh;
  int64_t dgh_off;
  Tensor* dh_out = nullptr;  // null: not written
  int64_t dho_off = 0;
};

// Batch row b of the gate-backward kernel (see the header for the formulas).
void gate_backward_row_cpu(const GateBwdIo& io, int64_t b, int64_t H) {
  const float* dout = io.dout.t->data() + io.dout.off + b * H;
  const float* dhi = io.dh_in.t ? io.dh_in.t->data() + io.dh_in.off + b * H : nullptr;
  const float* gates = io.gates.t->data() + io.gates.off + b * 4 * H;
  const float* hp = io.h_prev.t ? io.h_prev.t->data() + io.h_prev.off + b * H : nullptr;
  float* dxp = io.dxp->data() + io.dxp_off + b * 3 * H;
  float* dgh = io.dgh->data() + io.dgh_off + b * 3 * H;
  float* dho = io.dh_out ? io.dh_out->data() + io.dho_off + b * H : nullptr;
  for (int64_t j = 0; j < H; ++j) {
    const float* a = gates + j;
    const float r = a[0], z = a[H], n = a[2 * H], hn = a[3 * H];
    const float h = hp ? hp[j] : 0.0f;
    const float dH = dout[j] + (dhi ? dhi[j] : 0.0f);
    const float dn = dH * (1.0f - z), dz = dH * (h - n);
    const float da_n = dn * (1.0f - n * n);
    const float da_r = da_n * hn * r * (1.0f - r);
    const float da_z = dz * z * (1.0f - z);
    float* x = dxp + j;
    float* g = dgh + j;
    x[0] = da_r;
    x[H] = da_z;
    x[2 * H] = da_n;
    g[0] = da_r;
    g[H] = da_z;
    g[2 * H] = r * da_n;
    if (dho) dho[j] = dH * z;
  }
}

void gate_backward_cpu(const GateBwdIo& io, int64_t B, int64_t H) {
  detail::for_gate_rows(B, H, [&](int64_t b) { gate_backward_row_cpu(io, b, H); });
}

void gate_backward(Context& ctx, int64_t B, int64_t H, const GateBwdIo& io) {
  if (ctx.is_cpu()) return gate_backward_cpu(io, B, H);
  const uint32_t flags =
      (io.dh_in.t ? kHasDh : 0) | (io.h_prev.t ? kHasH : 0) | (io.dh_out ? kWriteDh : 0);
  GateBwdPush push{to_u32(B, "gru_backward: B"),
                   to_u32(H, "gru_backward: H"),
                   to_u32(io.dout.off, "gru_backward: dout.off"),
                   to_u32(io.dh_in.off, "gru_backward: dh_in.off"),
                   to_u32(io.gates.off, "gru_backward: gates.off"),
                   to_u32(io.h_prev.off, "gru_backward: h_prev.off"),
                   to_u32(io.dxp_off, "gru_backward: dxp_off"),
                   to_u32(io.dgh_off, "gru_backward: dgh_off"),
                   to_u32(io.dho_off, "gru_backward: dho_off"),
                   flags};
  const vk::Buffer& dummy = ctx.dummy();
  auto buf = [&](const At& a) -> const vk::Buffer& { return a.t ? a.t->buffer() : dummy; };
  ctx.sequence().dispatch(
      ctx.device().kernel("gru_backward"),
      {vk::in(io.dout.t->buffer()), vk::in(buf(io.dh_in)), vk::in(io.gates.t->buffer()),
       vk::in(buf(io.h_prev)), vk::out(io.dxp->buffer()), vk::out(io.dgh->buffer()),
       io.dh_out ? vk::inout(io.dh_out->buffer()) : vk::out(dummy)},
      push, {to_u32((B * H + 63) / 64, "gru_backward: workgroups"), 1, 1},
      {20.0 * B * H, 4.0 * B * H * 14});
}

}  // namespace

GruGrads gru_grads(Context& ctx, const GruWeights& w) {
  GruGrads g;
  const int64_t H = w.hidden, H3 = 3 * H;
  for (const GruLayer& L : w.layers)
    g.layers.push_back(
        {ctx.zeros({H3, L.in}), ctx.zeros({H3, H}), ctx.zeros({H3}), ctx.zeros({H3})});
  return g;
}

void gru_backward(Context& ctx, const GruWeights& w, const Tensor& x, const Tensor& h0,
                  const GruActivations& acts, const Tensor& out, const Tensor& dout,
                  const Tensor* dh_n, Tensor* dx, Tensor* dh0, GruGrads& grads) {
  const int64_t L = static_cast<int64_t>(w.layers.size()), H = w.hidden, H3 = 3 * H;
  const auto [T, B] = check_gru_sequence("gru_backward", w, x, h0, out);
  expect_shape("gru_backward", "dout", dout, {T, B, H});
  if (dh_n) expect_shape("gru_backward", "dh_n", *dh_n, {L, B, H});
  if (dx) expect_shape("gru_backward", "dx", *dx, {T, B, w.input});
  if (dh0) expect_shape("gru_backward", "dh0", *dh0, {L, B, H});
  check(acts.gates.size() == size_t(L) && acts.outputs.size() == size_t(L - 1) && acts.T == T &&
            acts.B == B,
        "gru_backward: the activations were not saved for this GRU and input");
  check(grads.layers.size() == size_t(L), "gru_backward: grads were made for another GRU");
  for (int64_t l = 0; l < L; ++l) {
    expect_shape("gru_backward", "grad w_ih", grads.layers[l].w_ih, {H3, w.layers[l].in});
    expect_shape("gru_backward", "grad w_hh", grads.layers[l].w_hh, {H3, H});
    expect_shape("gru_backward", "grad b_ih", grads.layers[l].b_ih, {H3});
    expect_shape("gru_backward", "grad b_hh", grads.layers[l].b_hh, {H3});
  }
  if (B == 0) return;

  Tensor dxp = ctx.zeros({T * B, H3}), dgh = ctx.zeros({T * B, H3});
  Tensor dseq = L > 1 ? ctx.zeros({T, B, H}) : Tensor();
  Tensor carry_scratch = dh0 ? Tensor() : ctx.zeros({B, H});
  Tensor ones = ctx.ones(T * B);

  for (int64_t l = L - 1; l >= 0; --l) {
    const GruLayer& Ly = w.layers[l];
    GruLayerGrads& G = grads.layers[l];
    const Tensor& X = l == 0 ? x : acts.outputs[l - 1];
    const Tensor& O = l == L - 1 ? out : acts.outputs[l];
    const Tensor& dO = l == L - 1 ? dout : dseq;
    Tensor& carry = dh0 ? *dh0 : carry_scratch;
    const int64_t carry_off = dh0 ? l * B * H : 0;

    for (int64_t t = T - 1; t >= 0; --t) {
      GateBwdIo io;
      io.dout = {&dO, t * B * H};
      if (t < T - 1)
        io.dh_in = {&carry, carry_off};
      else if (dh_n)
        io.dh_in = {dh_n, l * B * H};
      io.gates = {&acts.gates[l], t * B * 4 * H};
      if (t > 0)
        io.h_prev = {&O, (t - 1) * B * H};
      else if (!h0.empty())
        io.h_prev = {&h0, l * B * H};
      io.dxp = &dxp;
      io.dxp_off = t * B * H3;
      io.dgh = &dgh;
      io.dgh_off = t * B * H3;
      const bool need_dh = t > 0 || dh0;
      if (need_dh) {
        io.dh_out = &carry;
        io.dho_off = carry_off;
      }
      gate_backward(ctx, B, H, io);
      if (need_dh) {  // dh_prev += d(gh)_t · W_hh
        // GEMV path for few rows: W_hh as [H, 3H] rows (the packed w_t)
        const GemmArgs g{.M = B,
                         .N = H,
                         .K = H3,
                         .trans_b = takes_gemv_path(B),
                         .beta = 1.0f,
                         .a_offset = t * B * H3,
                         .c_offset = carry_off};
        gemm(ctx, dgh, g.trans_b ? Ly.hh.w_t : Ly.hh.w, Tensor(), carry, g);
      }
    }

    // dW_ih += d(xp)ᵀ · X over all T·B rows
    const GemmArgs gw{.M = H3, .N = Ly.in, .K = T * B, .trans_a = true, .beta = 1.0f};
    gemm(ctx, dxp, X, Tensor(), G.w_ih, gw);
    if (T > 1) {  // dW_hh += d(gh)[1:]ᵀ · O[:-1]
      const GemmArgs gh{
          .M = H3, .N = H, .K = (T - 1) * B, .trans_a = true, .beta = 1.0f, .a_offset = B * H3};
      gemm(ctx, dgh, O, Tensor(), G.w_hh, gh);
    }
    if (!h0.empty()) {  // dW_hh += d(gh)[0]ᵀ · h0[l]
      const GemmArgs gh{
          .M = H3, .N = H, .K = B, .trans_a = true, .beta = 1.0f, .b_offset = l * B * H};
      gemm(ctx, dgh, h0, Tensor(), G.w_hh, gh);
    }
    for (auto [src, db] : {std::pair<Tensor*, Tensor*>{&dxp, &G.b_ih}, {&dgh, &G.b_hh}}) {
      const GemmArgs gb{.M = 1, .N = H3, .K = T * B, .beta = 1.0f};  // db += 1ᵀ · d(·)
      gemm(ctx, ones, *src, Tensor(), *db, gb);
    }
    Tensor* din = l > 0 ? &dseq : dx;
    if (din) {  // the layer input's gradient: d(xp) · W_ih
      const GemmArgs gi{.M = T * B, .N = Ly.in, .K = H3};
      gemm(ctx, dxp, Ly.ih.w, Tensor(), *din, gi);
    }
  }
}

}  // namespace casg
