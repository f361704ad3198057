#include "kernels/layernorm.hpp"

#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "core/narrow.hpp"
#include "runtime/kernel.hpp"

namespace casg {
namespace {

struct NormPush {
  uint32_t rows, D, G, Cg, gdiv;
  float eps;
  uint32_t affine, stats;
};

struct NormBackwardPush {
  uint32_t rows, D, affine, mode, write0, write1;
};

vk::Groups row_groups(int64_t rows) {
  const uint32_t n = static_cast<uint32_t>(std::max<int64_t>(rows, 1));
  const uint32_t gx = std::min<uint32_t>(n, 65535);
  return {gx, (n + gx - 1) / gx, 1};
}

int64_t last_dim(const char* op, const Tensor& x) {
  check(x.rank() >= 1 && x.dim(-1) > 0,
        std::string(op) + ": input " + shape_str(x.shape()) + " has no last dim to normalize");
  return x.dim(-1);
}

}  // namespace

void layernorm_forward_cpu(const float* x, const float* gamma, const float* beta, float eps,
                           int64_t rows, int64_t D, float* y, float* mean, float* rstd) {
  for (int64_t r = 0; r < rows; ++r) {
    const float* xr = x + r * D;
    double s = 0;
    for (int64_t i = 0; i < D; ++i) s += xr[i];
    const double mu = s / D;
    double v = 0;
    for (int64_t i = 0; i < D; ++i) v += (xr[i] - mu) * (xr[i] - mu);
    const double rs = 1.0 / std::sqrt(v / D + eps);
    for (int64_t i = 0; i < D; ++i) {
      double o = (xr[i] - mu) * rs;
      if (gamma) o = o * gamma[i] + (beta ? beta[i] : 0.0f);
      y[r * D + i] = static_cast<float>(o);
    }
    if (mean) mean[r] = static_cast<float>(mu);
    if (rstd) rstd[r] = static_cast<float>(rs);
  }
}

void layernorm_backward_cpu(const float* dy, const float* x, const float* gamma, const float* mean,
                            const float* rstd, int64_t rows, int64_t D, float* dx, float* dgamma,
                            float* dbeta) {
  for (int64_t r = 0; r < rows; ++r) {
    const float* xr = x + r * D;
    const float* dr = dy + r * D;
    const double mu = mean[r], rs = rstd[r];
    double sg = 0, sgx = 0;
    for (int64_t i = 0; i < D; ++i) {
      const double g = gamma ? double(dr[i]) * gamma[i] : dr[i];
      const double xh = (xr[i] - mu) * rs;
      sg += g;
      sgx += g * xh;
      if (dgamma) dgamma[i] += static_cast<float>(dr[i] * xh);
      if (dbeta) dbeta[i] += dr[i];
    }
    if (!dx) continue;
    const double mg = sg / D, mgx = sgx / D;
    for (int64_t i = 0; i < D; ++i) {
      const double g = gamma ? double(dr[i]) * gamma[i] : dr[i];
      const double xh = (xr[i] - mu) * rs;
      dx[r * D + i] = static_cast<float>(rs * (g - mg - xh * mgx));
    }
  }
}

namespace detail {

void expect_affine(const char* op, const Tensor& gamma, const Tensor& beta, int64_t n) {
  check(gamma.empty() == beta.empty(),
        std::string(op) + ": gamma and beta must both be given or both empty");
  if (!gamma.empty()) {
    expect_shape(op, "gamma", gamma, {n});
    expect_shape(op, "beta", beta, {n});
  }
}

void norm_rows(Context& ctx, const Tensor& x, const Tensor& gamma, const Tensor& beta, float eps,
               int64_t rows, int64_t D, int64_t G, int64_t Cg, int64_t gdiv, Tensor& y,
               Tensor* mean, Tensor* rstd) {
  if (rows == 0) return;
  const bool affine = !gamma.empty();
  const bool stats = mean != nullptr;
  NormPush p{to_u31(rows, "layernorm: rows"),
             to_u31(D, "layernorm: D"),
             to_u31(G, "layernorm: groups"),
             to_u31(Cg, "layernorm: channels per group"),
             to_u31(gdiv, "layernorm: divisor"),
             eps,
             affine ? 1u : 0u,
             stats ? 1u : 0u};
  const uint32_t sg = ctx.device().subgroup_lanes();
  ctx.sequence().dispatch(ctx.device().kernel("norm", {sg}),
                          {vk::in(x.buffer()), vk::in(affine ? gamma.buffer() : ctx.dummy()),
                           vk::in(affine ? beta.buffer() : ctx.dummy()), vk::out(y.buffer()),
                           vk::out(stats ? mean->buffer() : ctx.dummy()),
                           vk::out(stats ? rstd->buffer() : ctx.dummy())},
                          p, row_groups(rows), {8.0 * x.numel(), 12.0 * x.numel()});
}

}  // namespace detail

void layernorm_forward(Context& ctx, const Tensor& x, const Tensor& gamma, const Tensor& beta,
                       float eps, Tensor& y, Tensor* mean, Tensor* rstd) {
  const int64_t D = last_dim("layernorm", x), rows = x.numel() / D;
  expect_shape("layernorm", "output", y, x.shape());
  detail::expect_affine("layernorm", gamma, beta, D);
  check((mean == nullptr) == (rstd == nullptr), "layernorm: save both mean and rstd or neither");
  if (mean) {
    expect_shape("layernorm", "mean", *mean, {rows});
    expect_shape("layernorm", "rstd", *rstd, {rows});
  }
  if (ctx.is_cpu()) {
    layernorm_forward_cpu(x.data(), gamma.empty() ? nullptr : gamma.data(),
                          beta.empty() ? nullptr : beta.data(), eps, rows, D, y.data(),
                          mean ? mean->data() : nullptr, rstd ? rstd->data() : nullptr);
    return;
  }
  detail::norm_rows(ctx, x, gamma, beta, eps, rows, D, 1, 0, 1, y, mean, rstd);
}

void layernorm_backward(Context& ctx, const Tensor& dy, const Tensor& x, const Tensor& gamma,
                        const Tensor& mean, const Tensor& rstd, Tensor* dx, Tensor* dgamma,
                        Tensor* dbeta) {
  const int64_t D = last_dim("layernorm_backward", x), rows = x.numel() / D;
  expect_shape("layernorm_backward", "dy", dy, x.shape());
  expect_shape("layernorm_backward", "mean", mean, {rows});
  expect_shape("layernorm_backward", "rstd", rstd, {rows});
  if (!gamma.empty()) expect_shape("layernorm_backward", "gamma", gamma, {D});
  check(!gamma.empty() || (!dgamma && !dbeta),
        "layernorm_backward: dgamma/dbeta requested without gamma");
  if (dx) expect_shape("layernorm_backward", "dx", *dx, x.shape());
  if (dgamma) expect_shape("layernorm_backward", "dgamma", *dgamma, {D});
  if (dbeta) expect_shape("layernorm_backward", "dbeta", *dbeta, {D});
  if (ctx.is_cpu()) {
    layernorm_backward_cpu(dy.data(), x.data(), gamma.empty() ? nullptr : gamma.data(), mean.data(),
                           rstd.data(), rows, D, dx ? dx->data() : nullptr,
                           dgamma ? dgamma->data() : nullptr, dbeta ? dbeta->data() : nullptr);
    return;
  }
  if (rows == 0) return;
  const uint32_t sg = ctx.device().subgroup_lanes();
  vk::Kernel& kernel = ctx.device().kernel("layernorm_backward", {sg});
  const vk::Buffer& g = gamma.empty() ? ctx.dummy() : gamma.buffer();
  const uint32_t affine = gamma.empty() ? 0u : 1u;
  const double bytes = 4.0 * 3 * x.numel();
  if (dx) {
    NormBackwardPush p{to_u31(rows, "layernorm: rows"), to_u31(D, "layernorm: D"), affine, 0, 1, 0};
    ctx.sequence().dispatch(
        kernel,
        {vk::in(dy.buffer()), vk::in(x.buffer()), vk::in(g), vk::in(mean.buffer()),
         vk::in(rstd.buffer()), vk::out(dx->buffer()), vk::out(ctx.dummy())},
        p, row_groups(rows), {10.0 * x.numel(), bytes});
  }
  if (dgamma || dbeta) {
    NormBackwardPush p{to_u31(rows, "layernorm: rows"),
                       to_u31(D, "layernorm: D"),
                       affine,
                       1,
                       dgamma ? 1u : 0u,
                       dbeta ? 1u : 0u};
    ctx.sequence().dispatch(
        kernel,
        {vk::in(dy.buffer()), vk::in(x.buffer()), vk::in(g), vk::in(mean.buffer()),
         vk::in(rstd.buffer()), vk::inout(dgamma ? dgamma->buffer() : ctx.dummy()),
         vk::inout(dbeta ? dbeta->buffer() : ctx.dummy())},
        p, row_groups((D + sg - 1) / sg), {5.0 * x.numel(), bytes});
  }
}

}  // namespace casg
