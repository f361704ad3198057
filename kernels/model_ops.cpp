#include "kernels/model_ops.hpp"

#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "kernels/concat.hpp"
#include "kernels/elementwise.hpp"
#include "runtime/kernel.hpp"

namespace casg {
namespace {

struct Push {
  uint32_t mode, n, R, C;
  float temperature;
};

void dispatch(Context& ctx, const Push& p, const Tensor& x, const Tensor* aux, Tensor& y) {
  if (p.n == 0) return;
  const uint32_t groups = (p.n + 63) / 64;
  const uint32_t gx = std::min<uint32_t>(groups, 65535), gy = (groups + gx - 1) / gx;
  ctx.sequence().dispatch(
      ctx.device().kernel("model_ops"),
      {vk::in(x.buffer()), vk::in(aux ? aux->buffer() : ctx.dummy()), vk::out(y.buffer())}, p,
      {gx, gy, 1}, {double(p.n), 8.0 * p.n});
}

}  // namespace

void transpose_last2(Context& ctx, const Tensor& x, Tensor& y) {
  check(x.rank() == 2 || x.rank() == 3, "transpose: " + shape_str(x.shape()) + " is not [B, R, C]");
  const int64_t B = x.rank() == 3 ? x.dim(0) : 1, R = x.dim(-2), C = x.dim(-1);
  check(y.numel() == x.numel() && y.dim(-1) == R && y.dim(-2) == C,
        "transpose: output " + shape_str(y.shape()) + " does not match " + shape_str(x.shape()));
  check(x.numel() <= INT32_MAX, "transpose: tensor too large");
  if (ctx.is_cpu()) {
    const float* s = x.data();
    float* d = y.data();
    for (int64_t b = 0; b < B; ++b)
      for (int64_t r = 0; r < R; ++r)
        for (int64_t c = 0; c < C; ++c) d[(b * C + c) * R + r] = s[(b * R + r) * C + c];
    return;
  }
  dispatch(ctx, Push{0, uint32_t(x.numel()), uint32_t(R), uint32_t(C), 0.0f}, x, nullptr, y);
}

void reparameterize(Context& ctx, const Tensor& stats, const Tensor& eps, float temperature,
                    Tensor& z) {
  check(z.rank() == 2, "reparameterize: z must be [B, S]");
  const int64_t B = z.dim(0), S = z.dim(1);
  expect_shape("reparameterize", "stats", stats, {B, 2 * S});
  expect_shape("reparameterize", "eps", eps, {B, S});
  if (ctx.is_cpu()) {
    for (int64_t b = 0; b < B; ++b)
      for (int64_t s = 0; s < S; ++s) {
        const float mu = stats.data()[b * 2 * S + s], lv = stats.data()[b * 2 * S + S + s];
        z.data()[b * S + s] = mu + temperature * std::exp(0.5f * lv) * eps.data()[b * S + s];
      }
    return;
  }
  dispatch(ctx, Push{1, uint32_t(B * S), 0, uint32_t(S), temperature}, stats, &eps, z);
}

void reparameterize_backward(Context& ctx, const Tensor& stats, const Tensor& z, const Tensor& dz,
                             Tensor& dstats) {
  check(z.rank() == 2, "reparameterize_backward: z must be [B, S]");
  const int64_t B = z.dim(0), S = z.dim(1);
  expect_shape("reparameterize_backward", "stats", stats, {B, 2 * S});
  expect_shape("reparameterize_backward", "dz", dz, {B, S});
  expect_shape("reparameterize_backward", "dstats", dstats, {B, 2 * S});
  Tensor mu = ctx.zeros({B, S}), zm = ctx.zeros({B, S}), dlv = ctx.zeros({B, S}),
         d = ctx.zeros({B, 2 * S});
  slice(ctx, stats, 1, 0, S, mu);
  axpby(ctx, 1.0f, z, -1.0f, mu, zm);
  mul(ctx, dz, zm, dlv);
  scale(ctx, dlv, 0.5f, 0.0f, dlv);
  concat(ctx, {dz, dlv}, 1, d);
  add(ctx, dstats, d, dstats);
}

}  // namespace casg
