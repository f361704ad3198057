#include "kernels/gru.hpp"

#include <cmath>
#include <cstring>

#include "core/error.hpp"
#include "core/narrow.hpp"
#include "kernels/concat.hpp"
#include "kernels/linear.hpp"
#include "kernels/parallel.hpp"
#include "runtime/kernel.hpp"

namespace casg {
namespace {

constexpr uint32_t kHasH = 1, kWriteLast = 2, kSaveActs = 4;

struct GatePush {
  uint32_t B, H;
  uint32_t xp_off, gh_off, hp_off, ho_off, hl_off, act_off;
  uint32_t flags;
};

float sigmoid(float v) { return 1.0f / (1.0f + std::exp(-v)); }

// Where one gate-kernel call reads and writes: a tensor and an element offset each.
struct GateIo {
  const Tensor* xp;
  int64_t xp_off = 0;
  const Tensor* gh = nullptr;  // with h_prev; null when h = 0
  int64_t gh_off = 0;
  const Tensor* h_prev = nullptr;
  int64_t hp_off = 0;
  Tensor* h_out;
  int64_t ho_off = 0;
  Tensor* h_last = nullptr;
  int64_t hl_off = 0;
  Tensor* acts = nullptr;
  int64_t act_off = 0;
};

// Batch row b of the gate kernel: h = (1 - z) n + z h_prev from the two projections.
void gate_row_cpu(const GateIo& io, const float* b_hh, int64_t b, int64_t H) {
  const float* x = io.xp->data() + io.xp_off + b * 3 * H;
  const float* g = io.gh ? io.gh->data() + io.gh_off + b * 3 * H : nullptr;
  const float* hp = io.h_prev ? io.h_prev->data() + io.hp_off + b * H : nullptr;
  float* ho = io.h_out->data() + io.ho_off + b * H;
  float* hl = io.h_last ? io.h_last->data() + io.hl_off + b * H : nullptr;
  float* acts = io.acts ? io.acts->data() + io.act_off + b * 4 * H : nullptr;
  for (int64_t j = 0; j < H; ++j) {
    const float r = sigmoid(x[j] + (g ? g[j] : 0.0f) + b_hh[j]);
    const float z = sigmoid(x[H + j] + (g ? g[H + j] : 0.0f) + b_hh[H + j]);
    const float hn = (g ? g[2 * H + j] : 0.0f) + b_hh[2 * H + j];
    const float n = std::tanh(x[2 * H + j] + r * hn);
    const float h = hp ? hp[j] : 0.0f;
    const float hv = (1.0f - z) * n + z * h;
    ho[j] = hv;
    if (hl) hl[j] = hv;
    if (acts) {
      float* a = acts + j;
      a[0] = r;
      a[H] = z;
      a[2 * H] = n;
      a[3 * H] = hn;
    }
  }
}

// Three transcendentals an element: the threads take batch rows when there are enough.
void gates_cpu(const GateIo& io, const float* b_hh, int64_t B, int64_t H) {
  detail::for_gate_rows(B, H, [&](int64_t b) { gate_row_cpu(io, b_hh, b, H); });
}

void gates(Context& ctx, const GruLayer& L, int64_t B, int64_t H, const GateIo& io) {
  if (ctx.is_cpu()) {
    gates_cpu(io, L.b_hh.data(), B, H);
    return;
  }
  uint32_t flags = (io.gh ? kHasH : 0) | (io.h_last ? kWriteLast : 0) | (io.acts ? kSaveActs : 0);
  GatePush push{to_u32(B, "gru: B"),
                to_u32(H, "gru: H"),
                to_u32(io.xp_off, "gru: xp_off"),
                to_u32(io.gh_off, "gru: gh_off"),
                to_u32(io.hp_off, "gru: hp_off"),
                to_u32(io.ho_off, "gru: ho_off"),
                to_u32(io.hl_off, "gru: hl_off"),
                to_u32(io.act_off, "gru: act_off"),
                flags};
  const vk::Buffer& dummy = ctx.dummy();
  const uint32_t groups = static_cast<uint32_t>((B * H + 63) / 64);
  ctx.sequence().dispatch(
      ctx.device().kernel("gru_gates"),
      {vk::in(io.xp->buffer()), vk::in(io.gh ? io.gh->buffer() : dummy), vk::in(L.b_hh.buffer()),
       vk::in(io.h_prev ? io.h_prev->buffer() : dummy), vk::out(io.h_out->buffer()),
       vk::out(io.h_last ? io.h_last->buffer() : dummy),
       vk::out(io.acts ? io.acts->buffer() : dummy)},
      push, {groups, 1, 1}, {20.0 * B * H, 4.0 * B * H * (io.acts ? 13 : 9)});
}

}  // namespace

namespace detail {

void for_gate_rows(int64_t B, int64_t H, const std::function<void(int64_t)>& row) {
  // Gate elements below which the loop stays on one thread.
  constexpr int64_t kMinParallelElements = 1 << 14;
  if (B * H < kMinParallelElements) {
    for (int64_t b = 0; b < B; ++b) row(b);
    return;
  }
  parallel_for(B, row);
}

}  // namespace detail

GruWeights pack_gru(Context& ctx, int64_t input, int64_t hidden,
                    const std::vector<GruLayerParams>& layers) {
  check(input > 0 && hidden > 0 && !layers.empty(),
        "pack_gru: needs input > 0, hidden > 0 and at least one layer");
  GruWeights w;
  w.input = input;
  w.hidden = hidden;
  const int64_t H3 = 3 * hidden;
  for (size_t l = 0; l < layers.size(); ++l) {
    const GruLayerParams& p = layers[l];
    check(p.w_ih && p.w_hh, "pack_gru: layer " + std::to_string(l) + " lacks weights");
    GruLayer L;
    L.in = l == 0 ? input : hidden;
    const std::vector<float> zeros(static_cast<size_t>(H3), 0.0f);
    for (const QuantizedMatrix* q : {p.q_ih, p.q_hh})
      check(!q || (q->rows == H3 && q->cols == (q == p.q_ih ? L.in : hidden)),
            "pack_gru: layer " + std::to_string(l) + "'s stored weight has another shape");
    const float* b_ih = p.b_ih ? p.b_ih : zeros.data();
    L.ih = p.q_ih ? pack_linear_quantized(ctx, *p.q_ih, b_ih)
                  : pack_linear(ctx, p.w_ih, b_ih, H3, L.in);
    L.hh = p.q_hh ? pack_linear_quantized(ctx, *p.q_hh, nullptr)
                  : pack_linear(ctx, p.w_hh, nullptr, H3, hidden);
    L.b_hh = ctx.from({H3}, p.b_hh ? p.b_hh : zeros.data());
    w.layers.push_back(std::move(L));
  }
  return w;
}

GruActivations gru_activations(Context& ctx, const GruWeights& w, int64_t T, int64_t B) {
  GruActivations a;
  a.T = T;
  a.B = B;
  const int64_t L = static_cast<int64_t>(w.layers.size());
  for (int64_t l = 0; l < L; ++l) {
    a.gates.push_back(ctx.zeros({T, B, 4 * w.hidden}));
    if (l + 1 < L) a.outputs.push_back(ctx.zeros({T, B, w.hidden}));
  }
  return a;
}

std::pair<int64_t, int64_t> check_gru_sequence(const char* op, const GruWeights& w, const Tensor& x,
                                               const Tensor& h0, const Tensor& out) {
  const int64_t L = static_cast<int64_t>(w.layers.size()), H = w.hidden;
  check(L > 0, std::string(op) + ": no layers (call pack_gru)");
  check(x.rank() == 3 && x.dim(2) == w.input && x.dim(0) >= 1,
        std::string(op) + ": x has shape " + shape_str(x.shape()) + ", expected [T >= 1, B, " +
            std::to_string(w.input) + "]");
  const int64_t T = x.dim(0), B = x.dim(1);
  expect_shape(op, "out", out, {T, B, H});
  if (!h0.empty()) expect_shape(op, "h0", h0, {L, B, H});
  return {T, B};
}

void gru_forward(Context& ctx, const GruWeights& w, const Tensor& x, const Tensor& h0, Tensor& out,
                 Tensor* h_n, GruActivations* acts) {
  const int64_t L = static_cast<int64_t>(w.layers.size()), H = w.hidden, H3 = 3 * H;
  const auto [T, B] = check_gru_sequence("gru_forward", w, x, h0, out);
  if (h_n) expect_shape("gru_forward", "h_n", *h_n, {L, B, H});
  if (acts) {
    check(acts->gates.size() == size_t(L) && acts->outputs.size() == size_t(L - 1),
          "gru_forward: activations were made for another GRU (call gru_activations)");
    for (int64_t l = 0; l < L; ++l) {
      expect_shape("gru_forward", "activations gates", acts->gates[l], {T, B, 4 * H});
      if (l + 1 < L)
        expect_shape("gru_forward", "activations outputs", acts->outputs[l], {T, B, H});
    }
  }
  if (B == 0) return;
  // Layer l writes dst(l); without saved activations every layer reuses `out` (the projection
  // GEMM has consumed layer l−1's states before layer l's steps overwrite them).
  auto dst = [&](int64_t l) -> Tensor& { return (acts && l + 1 < L) ? acts->outputs[l] : out; };

  Tensor xp = ctx.empty({T * B, H3}), gh = ctx.empty({B, H3});  // written whole before read
  for (int64_t l = 0; l < L; ++l) {
    const GruLayer& Ly = w.layers[l];
    linear_into(ctx, l == 0 ? x : dst(l - 1), Ly.ih, xp, {.rows = T * B});
    Tensor& o = dst(l);
    for (int64_t t = 0; t < T; ++t) {
      GateIo io;
      io.xp = &xp;
      io.xp_off = t * B * H3;
      if (t > 0 || !h0.empty()) {
        io.h_prev = t > 0 ? &o : &h0;
        io.hp_off = t > 0 ? (t - 1) * B * H : l * B * H;
        linear_into(ctx, *io.h_prev, Ly.hh, gh,
                    {.rows = B, .x_offset = io.hp_off, .with_bias = false});
        io.gh = &gh;
      }
      io.h_out = &o;
      io.ho_off = t * B * H;
      if (h_n && t == T - 1) {
        io.h_last = h_n;
        io.hl_off = l * B * H;
      }
      if (acts) {
        io.acts = &acts->gates[l];
        io.act_off = t * B * 4 * H;
      }
      gates(ctx, Ly, B, H, io);
    }
  }
}

Tensor gru_step_products(Context& ctx, const GruWeights& w, int64_t B) {
  return ctx.empty({2, B, 3 * w.hidden});  // both halves written before they are read
}

void gru_step(Context& ctx, const GruWeights& w, const Tensor& x_t, Tensor& h, Tensor& products,
              GruActivations* acts) {
  const int64_t L = static_cast<int64_t>(w.layers.size()), H = w.hidden, H3 = 3 * H;
  check(L > 0, "gru_step: no layers (call pack_gru)");
  check(x_t.rank() == 2 && x_t.dim(1) == w.input, "gru_step: x_t has shape " +
                                                      shape_str(x_t.shape()) + ", expected [B, " +
                                                      std::to_string(w.input) + "]");
  const int64_t B = x_t.dim(0);
  expect_shape("gru_step", "h", h, {L, B, H});
  expect_shape("gru_step", "products", products, {2, B, H3});
  if (acts) {
    check(acts->T == 1 && acts->B == B && acts->gates.size() == size_t(L),
          "gru_step: activations were made for another step (gru_activations(w, 1, B))");
  }
  if (B == 0) return;
  // Layer l reads h[l-1] (already updated: a stacked GRU feeds the new state up) and h[l],
  // which the gate kernel then overwrites element by element.
  for (int64_t l = 0; l < L; ++l) {
    const GruLayer& Ly = w.layers[l];
    linear_into(ctx, l == 0 ? x_t : h, Ly.ih, products,
                {.rows = B, .x_offset = l == 0 ? 0 : (l - 1) * B * H});
    linear_into(ctx, h, Ly.hh, products,
                {.rows = B, .x_offset = l * B * H, .y_offset = B * H3, .with_bias = false});
    GateIo io;
    io.xp = &products;
    io.gh = &products;
    io.gh_off = B * H3;
    io.h_prev = &h;
    io.hp_off = l * B * H;
    io.h_out = &h;
    io.ho_off = l * B * H;
    if (acts) io.acts = &acts->gates[l];
    gates(ctx, Ly, B, H, io);
    if (acts && l + 1 < L) slice(ctx, h, 0, l, 1, acts->outputs[l]);
  }
}

}  // namespace casg
