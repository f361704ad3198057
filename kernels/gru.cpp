#include "kernels/gru.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstring>

#include "core/error.hpp"
#include "kernels/elementwise.hpp"
#include "kernels/gemm.hpp"
#include "runtime/kernel.hpp"

namespace casg {
namespace {

using RowMajor = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using ConstMap = Eigen::Map<const RowMajor>;

struct CellPush {
  uint32_t B, H, In;
  uint32_t x_off, x_stride;
  uint32_t hp_off, ho_off, hl_off, act_off;
  uint32_t flags;
};
constexpr uint32_t kHasX = 1, kHZero = 2, kWriteLast = 4, kSaveActs = 8;

uint32_t u32(int64_t v) {
  check(v >= 0 && v <= UINT32_MAX, "gru: a size or offset exceeds 32 bits");
  return static_cast<uint32_t>(v);
}

float sigmoid(float v) { return 1.0f / (1.0f + std::exp(-v)); }

// CPU reference of one step for B rows. xp [B, 3H] holds W_ih x + b_ih; hp [B, H] or null
// (zeros); writes h_out [B, H] and, if acts, [B, 4H] = r | z | n | hn.
void cell_cpu(const float* xp, const float* hp, const GruLayer& L, int64_t B, int64_t H,
              float* h_out, float* acts) {
  const int64_t H3 = 3 * H;
  const float* b_hh = L.bias.data() + H3;
  RowMajor hh(B, H3);
  if (hp)
    hh.noalias() = ConstMap(hp, B, H) * ConstMap(L.w_hh_t.data(), H, H3);
  else
    hh.setZero();
  for (int64_t b = 0; b < B; ++b)
    for (int64_t j = 0; j < H; ++j) {
      const float* x = xp + b * H3;
      const float r = sigmoid(x[j] + (hh(b, j) + b_hh[j]));
      const float z = sigmoid(x[H + j] + (hh(b, H + j) + b_hh[H + j]));
      const float hn = hh(b, 2 * H + j) + b_hh[2 * H + j];
      const float n = std::tanh(x[2 * H + j] + r * hn);
      const float h = hp ? hp[b * H + j] : 0.0f;
      h_out[b * H + j] = (1.0f - z) * n + z * h;
      if (acts) {
        float* a = acts + b * 4 * H + j;
        a[0] = r;
        a[H] = z;
        a[2 * H] = n;
        a[3 * H] = hn;
      }
    }
}

// Per-batch-size tiles: all rows in one workgroup up to 8 (the GEMV shape), fewer columns per
// lane as rows grow to bound registers.
void cell_tiles(int64_t B, uint32_t& tb, uint32_t& tn) {
  tb = B <= 1 ? 1 : B <= 2 ? 2 : B <= 4 ? 4 : 8;
  tn = tb <= 2 ? 4 : tb == 4 ? 2 : 1;
}

struct CellArgs {
  const vk::Buffer* x;
  uint32_t x_off, x_stride;
  bool has_x;
  const vk::Buffer* hp;  // null: h_prev = 0
  uint32_t hp_off;
  const vk::Buffer* ho;
  uint32_t ho_off;
  const vk::Buffer* hl;  // null: none
  uint32_t hl_off;
  const vk::Buffer* acts;  // null: none
  uint32_t act_off;
};

void dispatch_cell(Context& ctx, const GruLayer& L, int64_t B, int64_t H, const CellArgs& a) {
  const uint32_t sg = std::clamp<uint32_t>(ctx.device().info().subgroup_size, 4, 64);
  uint32_t tb, tn;
  cell_tiles(B, tb, tn);
  vk::Kernel& kernel = ctx.device().kernel("gru_cell", {sg, tb, tn});
  uint32_t flags = 0;
  if (a.has_x) flags |= kHasX;
  if (!a.hp) flags |= kHZero;
  if (a.hl) flags |= kWriteLast;
  if (a.acts) flags |= kSaveActs;
  CellPush push{u32(B),    u32(H),   u32(L.in), a.x_off,   a.x_stride,
                a.hp_off, a.ho_off, a.hl_off,  a.act_off, flags};
  const vk::Buffer& dummy = ctx.dummy();
  const vk::Groups groups{static_cast<uint32_t>((H + sg * tn - 1) / (sg * tn)),
                          static_cast<uint32_t>((B + tb - 1) / tb), 1};
  const double k = (a.hp ? H : 0) + (a.has_x ? L.in : 0);
  const vk::Work work{2.0 * B * 3 * H * k, 4.0 * (3 * H * k + B * H * 3)};
  ctx.sequence().dispatch(
      kernel,
      {vk::in(*a.x), vk::in(L.w_ih_t.buffer()), vk::in(L.w_hh_t.buffer()), vk::in(L.bias.buffer()),
       vk::in(a.hp ? *a.hp : dummy), vk::out(*a.ho), vk::out(a.hl ? *a.hl : dummy),
       vk::out(a.acts ? *a.acts : dummy)},
      push, groups, work);
}

}  // namespace

GruWeights pack_gru(Context& ctx, int64_t input, int64_t hidden,
                    const std::vector<GruLayerParams>& layers) {
  check(input > 0 && hidden > 0 && !layers.empty(),
        "pack_gru: needs input > 0, hidden > 0 and at least one layer");
  GruWeights w;
  w.input = input;
  w.hidden = hidden;
  const int64_t H = hidden, H3 = 3 * hidden;
  for (size_t l = 0; l < layers.size(); ++l) {
    const GruLayerParams& p = layers[l];
    check(p.w_ih && p.w_hh, "pack_gru: layer " + std::to_string(l) + " lacks weights");
    const int64_t in = l == 0 ? input : hidden;
    std::vector<float> wih(static_cast<size_t>(in * H3)), whh(static_cast<size_t>(H * H3));
    for (int64_t o = 0; o < H3; ++o) {
      for (int64_t i = 0; i < in; ++i) wih[i * H3 + o] = p.w_ih[o * in + i];
      for (int64_t i = 0; i < H; ++i) whh[i * H3 + o] = p.w_hh[o * H + i];
    }
    std::vector<float> bias(static_cast<size_t>(2 * H3), 0.0f);
    if (p.b_ih) std::memcpy(bias.data(), p.b_ih, H3 * sizeof(float));
    if (p.b_hh) std::memcpy(bias.data() + H3, p.b_hh, H3 * sizeof(float));
    GruLayer L;
    L.in = in;
    L.w_ih_t = ctx.from({in, H3}, wih);
    L.w_hh_t = ctx.from({H, H3}, whh);
    L.b_ih = ctx.from({H3}, bias.data());
    L.bias = ctx.from({2 * H3}, bias);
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

void gru_forward(Context& ctx, const GruWeights& w, const Tensor& x, const Tensor& h0, Tensor& out,
                 Tensor* h_n, GruActivations* acts) {
  const int64_t L = static_cast<int64_t>(w.layers.size()), H = w.hidden, H3 = 3 * H;
  check(L > 0, "gru_forward: no layers (call pack_gru)");
  check(x.rank() == 3 && x.dim(2) == w.input && x.dim(0) >= 1,
        "gru_forward: x has shape " + shape_str(x.shape()) + ", expected [T >= 1, B, " +
            std::to_string(w.input) + "]");
  const int64_t T = x.dim(0), B = x.dim(1);
  expect_shape("gru_forward", "out", out, {T, B, H});
  if (!h0.empty()) expect_shape("gru_forward", "h0", h0, {L, B, H});
  if (h_n) expect_shape("gru_forward", "h_n", *h_n, {L, B, H});
  if (acts) {
    check(acts->gates.size() == size_t(L) && acts->outputs.size() == size_t(L - 1),
          "gru_forward: activations were made for another GRU (call gru_activations)");
    for (int64_t l = 0; l < L; ++l) {
      expect_shape("gru_forward", "activations gates", acts->gates[l], {T, B, 4 * H});
      if (l + 1 < L) expect_shape("gru_forward", "activations outputs", acts->outputs[l], {T, B, H});
    }
  }
  if (B == 0) return;
  // Layer l writes dst(l); without saved activations every layer reuses `out` (the projection
  // GEMM has consumed layer l−1's states before layer l's steps overwrite them).
  auto dst = [&](int64_t l) -> Tensor& { return (acts && l + 1 < L) ? acts->outputs[l] : out; };

  if (ctx.is_cpu()) {
    RowMajor xp(T * B, H3);
    for (int64_t l = 0; l < L; ++l) {
      const GruLayer& Ly = w.layers[l];
      const Tensor& in = l == 0 ? x : dst(l - 1);
      GemmArgs g;
      g.M = T * B;
      g.N = H3;
      g.K = Ly.in;
      gemm_cpu(in.data(), Ly.w_ih_t.data(), Ly.b_ih.data(), xp.data(), g);
      float* o = dst(l).data();
      for (int64_t t = 0; t < T; ++t) {
        const float* hp = t > 0 ? o + (t - 1) * B * H : h0.empty() ? nullptr : h0.data() + l * B * H;
        cell_cpu(xp.data() + t * B * H3, hp, Ly, B, H, o + t * B * H,
                 acts ? acts->gates[l].data() + t * B * 4 * H : nullptr);
      }
      if (h_n) std::memcpy(h_n->data() + l * B * H, o + (T - 1) * B * H, B * H * sizeof(float));
    }
    return;
  }

  Tensor xp = ctx.zeros({T * B, H3});
  ctx.keep_alive(xp);
  for (int64_t l = 0; l < L; ++l) {
    const GruLayer& Ly = w.layers[l];
    const Tensor& in = l == 0 ? x : dst(l - 1);
    GemmArgs g;
    g.M = T * B;
    g.N = H3;
    g.K = Ly.in;
    gemm(ctx, in, Ly.w_ih_t, Ly.b_ih, xp, g);
    const vk::Buffer& o = dst(l).buffer();
    for (int64_t t = 0; t < T; ++t) {
      CellArgs a{};
      a.x = &xp.buffer();
      a.x_off = u32(t * B * H3);
      a.x_stride = u32(H3);
      a.has_x = false;
      if (t > 0) {
        a.hp = &o;
        a.hp_off = u32((t - 1) * B * H);
      } else if (!h0.empty()) {
        a.hp = &h0.buffer();
        a.hp_off = u32(l * B * H);
      }
      a.ho = &o;
      a.ho_off = u32(t * B * H);
      if (h_n && t == T - 1) {
        a.hl = &h_n->buffer();
        a.hl_off = u32(l * B * H);
      }
      if (acts) {
        a.acts = &acts->gates[l].buffer();
        a.act_off = u32(t * B * 4 * H);
      }
      dispatch_cell(ctx, Ly, B, H, a);
    }
  }
}

void gru_step(Context& ctx, const GruWeights& w, const Tensor& x_t, Tensor& h) {
  const int64_t L = static_cast<int64_t>(w.layers.size()), H = w.hidden;
  check(L > 0, "gru_step: no layers (call pack_gru)");
  check(x_t.rank() == 2 && x_t.dim(1) == w.input,
        "gru_step: x_t has shape " + shape_str(x_t.shape()) + ", expected [B, " +
            std::to_string(w.input) + "]");
  const int64_t B = x_t.dim(0);
  expect_shape("gru_step", "h", h, {L, B, H});
  if (B == 0) return;
  Tensor& scratch = w.step_scratch[B];
  if (scratch.empty()) scratch = ctx.zeros({L, B, H});

  if (ctx.is_cpu()) {
    RowMajor xp(B, 3 * H);
    for (int64_t l = 0; l < L; ++l) {
      const GruLayer& Ly = w.layers[l];
      GemmArgs g;
      g.M = B;
      g.N = 3 * H;
      g.K = Ly.in;
      gemm_cpu(l == 0 ? x_t.data() : scratch.data() + (l - 1) * B * H, Ly.w_ih_t.data(),
               Ly.b_ih.data(), xp.data(), g);
      cell_cpu(xp.data(), h.data() + l * B * H, Ly, B, H, scratch.data() + l * B * H, nullptr);
    }
    std::memcpy(h.data(), scratch.data(), h.bytes());
    return;
  }

  // Each layer writes the scratch (its kernel reads all of h[l] while other workgroups write),
  // then one copy puts the new states into h.
  for (int64_t l = 0; l < L; ++l) {
    CellArgs a{};
    a.has_x = true;
    if (l == 0) {
      a.x = &x_t.buffer();
      a.x_stride = u32(w.input);
    } else {
      a.x = &scratch.buffer();
      a.x_off = u32((l - 1) * B * H);
      a.x_stride = u32(H);
    }
    a.hp = &h.buffer();
    a.hp_off = u32(l * B * H);
    a.ho = &scratch.buffer();
    a.ho_off = u32(l * B * H);
    dispatch_cell(ctx, w.layers[l], B, H, a);
  }
  scale(ctx, scratch, 1.0f, 0.0f, h);
}

}  // namespace casg
