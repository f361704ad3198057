#include "kernels/reparameterize.hpp"

#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "kernels/concat.hpp"
#include "kernels/elementwise.hpp"
#include "runtime/kernel.hpp"

namespace casg {
namespace {

struct ReparameterizePush {
  uint32_t n, S;
  float temperature;
};

}  // namespace

void reparameterize_cpu(const float* stats, const float* eps, int64_t B, int64_t S,
                        float temperature, float* z) {
  for (int64_t b = 0; b < B; ++b)
    for (int64_t s = 0; s < S; ++s) {
      const float mu = stats[b * 2 * S + s], lv = stats[b * 2 * S + S + s];
      z[b * S + s] = mu + temperature * std::exp(0.5f * lv) * eps[b * S + s];
    }
}

void reparameterize(Context& ctx, const Tensor& stats, const Tensor& eps, float temperature,
                    Tensor& z) {
  check(z.rank() == 2, "reparameterize: z " + shape_str(z.shape()) + " is not [B, S]");
  const int64_t B = z.dim(0), S = z.dim(1);
  expect_shape("reparameterize", "stats", stats, {B, 2 * S});
  expect_shape("reparameterize", "eps", eps, {B, S});
  if (ctx.is_cpu())
    return reparameterize_cpu(stats.data(), eps.data(), B, S, temperature, z.data());
  const int64_t n = B * S;
  if (n == 0) return;
  check(stats.numel() <= INT32_MAX, "reparameterize: tensor too large");
  const uint32_t groups = static_cast<uint32_t>((n + 63) / 64);
  const uint32_t gx = std::min<uint32_t>(groups, 65535), gy = (groups + gx - 1) / gx;
  ctx.sequence().dispatch(ctx.device().kernel("reparameterize"),
                          {vk::in(stats.buffer()), vk::in(eps.buffer()), vk::out(z.buffer())},
                          ReparameterizePush{uint32_t(n), uint32_t(S), temperature}, {gx, gy, 1},
                          {4.0 * n, 16.0 * n});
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
