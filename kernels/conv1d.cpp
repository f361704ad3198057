#include "kernels/conv1d.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <vector>

#include "core/error.hpp"
#include "core/narrow.hpp"
#include "kernels/gemm.hpp"
#include "kernels/tuner.hpp"
#include "runtime/kernel.hpp"

namespace casg {
namespace {

using RowMajor = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Map = Eigen::Map<RowMajor>;
using ConstMap = Eigen::Map<const RowMajor>;

struct ConvPush {
  uint32_t Cin, T, Cout, K, Tout;
  uint32_t stride, dilation, pad_left;
  uint32_t cin_g, cout_g;
  uint32_t replicate, has_bias, act;
  uint32_t co_blocks;  // workgroups along Cout per group (forward)
  uint32_t mode;       // conv1d_backward.comp: 0 dx gather, 1 db, 2 flip w, 3 fold dxpad
  uint32_t n;          // conv1d_backward.comp: invocations
  uint32_t batch;
  uint32_t tq;  // mode 3: length of dxpad
};

// Index into x's time axis for padded position p (relative to the unpadded start), or -1 for a
// zero-padded position.
inline int64_t source_index(int64_t p, int64_t T, Padding pad) {
  if (p >= 0 && p < T) return p;
  if (pad == Padding::replicate) return std::clamp<int64_t>(p, 0, T - 1);
  return -1;
}

// col[(ci*K + k), t] = xpad[ci, t*stride + k*dil - pad_left] for one batch and group.
void im2col(const Conv1dDims& d, const Conv1dArgs& a, const float* xg, int64_t cin_g, int64_t Tout,
            float* col) {
  const int64_t K = d.kernel, T = d.length;
  for (int64_t ci = 0; ci < cin_g; ++ci)
    for (int64_t k = 0; k < K; ++k) {
      float* row = col + (ci * K + k) * Tout;
      const float* xr = xg + ci * T;
      for (int64_t t = 0; t < Tout; ++t) {
        const int64_t s = source_index(t * a.stride + k * a.dilation - a.pad_left, T, a.padding);
        row[t] = s < 0 ? 0.0f : xr[s];
      }
    }
}

struct Checked {
  Conv1dDims d;
  int64_t Tout;
};

Checked check_args(const Tensor& x, const Tensor& w, const Conv1dArgs& a) {
  check(x.rank() == 3, "conv1d: input " + shape_str(x.shape()) + " is not [B, Cin, T]");
  check(w.rank() == 3, "conv1d: weight " + shape_str(w.shape()) + " is not [Cout, Cin/groups, K]");
  check(a.groups >= 1 && a.stride >= 1 && a.dilation >= 1 && a.pad_left >= 0 && a.pad_right >= 0,
        "conv1d: groups, stride, dilation must be >= 1 and padding >= 0");
  Conv1dDims d{x.dim(0), x.dim(1), x.dim(2), w.dim(0), w.dim(2)};
  check(d.in_channels % a.groups == 0 && d.out_channels % a.groups == 0,
        "conv1d: " + std::to_string(a.groups) + " groups do not divide Cin " +
            std::to_string(d.in_channels) + " and Cout " + std::to_string(d.out_channels));
  check(w.dim(1) == d.in_channels / a.groups,
        "conv1d: weight " + shape_str(w.shape()) + " expects " + std::to_string(w.dim(1)) +
            " input channels per group, input " + shape_str(x.shape()) + " has " +
            std::to_string(d.in_channels / a.groups));
  check(d.length >= 1 && d.kernel >= 1, "conv1d: empty input or kernel");
  check(x.numel() <= INT32_MAX && w.numel() <= INT32_MAX && d.batch <= 65535,
        "conv1d: input " + shape_str(x.shape()) + " too large for 32-bit indexing");
  return {d, conv1d_output_length(d.length, d.kernel, a)};
}

ConvPush make_push(const Conv1dDims& d, const Conv1dArgs& a, int64_t Tout) {
  ConvPush p{};
  p.Cin = to_u31(d.in_channels, "conv1d: Cin");
  p.T = to_u31(d.length, "conv1d: T");
  p.Cout = to_u31(d.out_channels, "conv1d: Cout");
  p.K = to_u31(d.kernel, "conv1d: K");
  p.Tout = to_u31(Tout, "conv1d: Tout");
  p.stride = to_u31(a.stride, "conv1d: stride");
  p.dilation = to_u31(a.dilation, "conv1d: dilation");
  p.pad_left = to_u31(a.pad_left, "conv1d: pad_left");
  p.cin_g = to_u31(d.in_channels / a.groups, "conv1d: Cin/groups");
  p.cout_g = to_u31(d.out_channels / a.groups, "conv1d: Cout/groups");
  p.replicate = a.padding == Padding::replicate ? 1u : 0u;
  p.act = static_cast<uint32_t>(a.act);
  p.batch = to_u31(d.batch, "conv1d: batch");
  return p;
}

// Output channels per workgroup (conv1d.comp, conv1d_dw.comp): each x load serves TM channels.
// At most `cap` (the forward's tile: kernels/variants.hpp; the weight gradient keeps 32), the next
// power of two for smaller groups.
uint32_t channel_tile(int64_t cout_g, uint32_t cap) {
  uint32_t tm = 1;
  while (tm < cap && tm < cout_g) tm *= 2;
  return tm;
}

}  // namespace

int64_t conv1d_output_length(int64_t T, int64_t K, const Conv1dArgs& a) {
  const int64_t span = a.dilation * (K - 1) + 1;
  const int64_t padded = T + a.pad_left + a.pad_right;
  check(padded >= span, "conv1d: padded input length " + std::to_string(padded) +
                            " is shorter than the kernel span " + std::to_string(span));
  return (padded - span) / a.stride + 1;
}

void conv1d_forward_cpu(const Conv1dDims& d, const Conv1dArgs& a, const float* x, const float* w,
                        const float* bias, float* y) {
  const int64_t Tout = conv1d_output_length(d.length, d.kernel, a);
  const int64_t cin_g = d.in_channels / a.groups, cout_g = d.out_channels / a.groups;
  const int64_t R = cin_g * d.kernel;
  std::vector<float> col(static_cast<size_t>(R * Tout));
  // The products go through gemm_cpu, which shares them among the CPU threads.
  // Y[cout_g, Tout] = W[cout_g, R] · col[R, Tout]
  const GemmArgs wx{.M = cout_g, .N = Tout, .K = R};
  for (int64_t b = 0; b < d.batch; ++b)
    for (int64_t g = 0; g < a.groups; ++g) {
      im2col(d, a, x + (b * d.in_channels + g * cin_g) * d.length, cin_g, Tout, col.data());
      float* yg = y + (b * d.out_channels + g * cout_g) * Tout;
      gemm_cpu(w + g * cout_g * R, col.data(), nullptr, yg, wx);
      Map Y(yg, cout_g, Tout);
      for (int64_t co = 0; co < cout_g; ++co)
        for (int64_t t = 0; t < Tout; ++t) {
          float v = Y(co, t);
          if (bias) v += bias[g * cout_g + co];
          Y(co, t) = activate_cpu(v, a.act);
        }
    }
}

void conv1d_backward_cpu(const Conv1dDims& d, const Conv1dArgs& a, const float* dy, const float* x,
                         const float* w, float* dx, float* dw, float* db) {
  const int64_t Tout = conv1d_output_length(d.length, d.kernel, a);
  const int64_t cin_g = d.in_channels / a.groups, cout_g = d.out_channels / a.groups;
  const int64_t K = d.kernel, T = d.length, R = cin_g * K;
  std::vector<float> col(dw ? static_cast<size_t>(R * Tout) : 0);
  std::vector<float> dcol(dx ? static_cast<size_t>(R * Tout) : 0);
  if (dx) std::fill(dx, dx + d.batch * d.in_channels * T, 0.0f);
  // dW[cout_g, R] += dY[cout_g, Tout] · col[R, Tout]ᵀ
  const GemmArgs gw{.M = cout_g, .N = R, .K = Tout, .trans_b = true, .beta = 1.0f};
  // dcol[R, Tout] = W[cout_g, R]ᵀ · dY[cout_g, Tout]
  const GemmArgs gx{.M = R, .N = Tout, .K = cout_g, .trans_a = true};
  for (int64_t b = 0; b < d.batch; ++b)
    for (int64_t g = 0; g < a.groups; ++g) {
      const float* dyg = dy + (b * d.out_channels + g * cout_g) * Tout;
      ConstMap dY(dyg, cout_g, Tout);
      if (db)
        for (int64_t co = 0; co < cout_g; ++co) db[g * cout_g + co] += dY.row(co).sum();
      if (dw) {
        im2col(d, a, x + (b * d.in_channels + g * cin_g) * T, cin_g, Tout, col.data());
        gemm_cpu(dyg, col.data(), nullptr, dw + g * cout_g * R, gw);
      }
      if (dx) {  // col2im of Wᵀ·dY: every window position adds into the x element it read
        gemm_cpu(w + g * cout_g * R, dyg, nullptr, dcol.data(), gx);
        float* dxg = dx + (b * d.in_channels + g * cin_g) * T;
        for (int64_t ci = 0; ci < cin_g; ++ci)
          for (int64_t k = 0; k < K; ++k)
            for (int64_t t = 0; t < Tout; ++t) {
              const int64_t s =
                  source_index(t * a.stride + k * a.dilation - a.pad_left, T, a.padding);
              if (s >= 0) dxg[ci * T + s] += dcol[size_t((ci * K + k) * Tout + t)];
            }
      }
    }
}

void conv1d_forward(Context& ctx, const Tensor& x, const Tensor& w, const Tensor& bias, Tensor& y,
                    const Conv1dArgs& a) {
  conv1d_forward(ctx, x, w, bias, y, a, ctx.is_cpu() ? TileVariant{} : device_variants(ctx).conv1d);
}

void conv1d_forward(Context& ctx, const Tensor& x, const Tensor& w, const Tensor& bias, Tensor& y,
                    const Conv1dArgs& a, const TileVariant& tile) {
  const Checked c = check_args(x, w, a);
  const Conv1dDims d = c.d;
  const int64_t Tout = c.Tout;
  expect_shape("conv1d", "output", y, {d.batch, d.out_channels, Tout});
  check(bias.empty() || bias.numel() == d.out_channels,
        "conv1d: bias has " + std::to_string(bias.numel()) + " elements, expected " +
            std::to_string(d.out_channels));
  if (ctx.is_cpu()) {
    conv1d_forward_cpu(d, a, x.data(), w.data(), bias.empty() ? nullptr : bias.data(), y.data());
    return;
  }
  const uint32_t sg = ctx.device().subgroup_lanes();
  const int64_t cout_g = d.out_channels / a.groups;
  const uint32_t tm = channel_tile(cout_g, tile.rows);
  uint32_t tn = 1;  // no more steps a lane than the output has
  while (tn < tile.cols && Tout > int64_t(sg) * tn) tn *= 2;
  ConvPush p = make_push(d, a, Tout);
  p.has_bias = bias.empty() ? 0u : 1u;
  p.co_blocks = static_cast<uint32_t>((cout_g + tm - 1) / tm);
  const vk::Groups groups{static_cast<uint32_t>((Tout + sg * tn - 1) / (sg * tn)),
                          to_u31(p.co_blocks * a.groups, "conv1d: Cout blocks"),
                          to_u31(d.batch, "conv1d: batch")};
  const double macs =
      double(d.batch) * d.out_channels * Tout * (d.in_channels / a.groups) * d.kernel;
  const vk::Work work{2.0 * macs, 4.0 * (x.numel() + w.numel() + y.numel())};
  ctx.sequence().dispatch(ctx.device().kernel("conv1d", {sg, tm, tn}),
                          {vk::in(x.buffer()), vk::in(w.buffer()),
                           vk::in(bias.empty() ? ctx.dummy() : bias.buffer()), vk::out(y.buffer())},
                          p, groups, work);
}

void conv1d_backward(Context& ctx, const Tensor& dy, const Tensor& x, const Tensor& w, Tensor* dx,
                     Tensor* dw, Tensor* db, const Conv1dArgs& a) {
  const Checked c = check_args(x, w, a);
  const Conv1dDims d = c.d;
  const int64_t Tout = c.Tout;
  expect_shape("conv1d_backward", "dy", dy, {d.batch, d.out_channels, Tout});
  if (dx) expect_shape("conv1d_backward", "dx", *dx, x.shape());
  if (dw) expect_shape("conv1d_backward", "dw", *dw, w.shape());
  if (db) expect_shape("conv1d_backward", "db", *db, {d.out_channels});
  if (ctx.is_cpu()) {
    conv1d_backward_cpu(d, a, dy.data(), x.data(), w.data(), dx ? dx->data() : nullptr,
                        dw ? dw->data() : nullptr, db ? db->data() : nullptr);
    return;
  }
  vk::Kernel& helper = ctx.device().kernel("conv1d_backward");
  const int64_t cin_g = d.in_channels / a.groups, cout_g = d.out_channels / a.groups;
  const double macs = double(d.batch) * d.out_channels * Tout * cin_g * d.kernel;
  // One conv1d_backward.comp dispatch of n invocations: reads (src, w, dy), writes out.
  auto run = [&](uint32_t mode, const Tensor& src, Tensor& out, bool accumulate, uint32_t tq,
                 double flops) {
    ConvPush p = make_push(d, a, Tout);
    p.mode = mode;
    p.n = to_u31(out.numel(), "conv1d: gradient size");
    p.tq = tq;
    const uint32_t wg = static_cast<uint32_t>((out.numel() + 63) / 64);
    const uint32_t gx = std::min<uint32_t>(wg, 65535), gy = (wg + gx - 1) / gx;
    ctx.sequence().dispatch(helper,
                            {vk::in(src.buffer()), vk::in(w.buffer()), vk::in(dy.buffer()),
                             accumulate ? vk::inout(out.buffer()) : vk::out(out.buffer())},
                            p, {gx, gy, 1}, {flops, 4.0 * (src.numel() + out.numel())});
  };
  if (dx && a.stride == 1) {
    // dxpad = conv(dy, w flipped and transposed, zero pad dil*(K-1) both sides): the gradient of
    // every padded position the forward read; folded onto x's elements after.
    const int64_t span = a.dilation * (d.kernel - 1);
    Tensor wt = ctx.empty({d.in_channels, cout_g, d.kernel});  // written whole by the transpose
    Tensor dxpad = ctx.empty({d.batch, d.in_channels, Tout + span});  // and by the convolution
    run(2, x, wt, false, 0, 0.0);
    const Conv1dArgs t{
        .dilation = a.dilation, .groups = a.groups, .pad_left = span, .pad_right = span};
    conv1d_forward(ctx, dy, wt, Tensor(), dxpad, t);
    run(3, dxpad, *dx, false, to_u31(Tout + span, "conv1d: padded length"), double(dx->numel()));
  } else if (dx) {
    run(0, x, *dx, false, 0, 2.0 * macs);
  }
  if (dw) {
    const uint32_t sg = ctx.device().subgroup_lanes();
    const uint32_t tm = channel_tile(cout_g, 32), tn = 4;
    ConvPush p = make_push(d, a, Tout);
    p.co_blocks = static_cast<uint32_t>((cout_g + tm - 1) / tm);
    const vk::Groups groups{static_cast<uint32_t>((cin_g * d.kernel + sg * tn - 1) / (sg * tn)),
                            to_u31(p.co_blocks * a.groups, "conv1d: Cout blocks"), 1};
    ctx.sequence().dispatch(ctx.device().kernel("conv1d_dw", {sg, tm, tn}),
                            {vk::in(x.buffer()), vk::in(dy.buffer()), vk::inout(dw->buffer())}, p,
                            groups, {2.0 * macs, 4.0 * (x.numel() + dy.numel() + 2 * w.numel())});
  }
  if (db) run(1, x, *db, true, 0, double(dy.numel()));
}

}  // namespace casg
