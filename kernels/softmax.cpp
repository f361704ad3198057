#include "kernels/softmax.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/error.hpp"
#include "runtime/kernel.hpp"

namespace casg {
namespace {

struct SoftmaxPush {
  uint32_t rows, D, mode;
};

void dispatch(Context& ctx, uint32_t mode, const Tensor& a, const Tensor& b, Tensor& out) {
  const int64_t D = a.dim(-1), rows = a.numel() / D;
  check(rows <= INT32_MAX && D <= INT32_MAX, "softmax: tensor too large");
  if (rows == 0) return;
  const uint32_t sg = ctx.device().subgroup_lanes();
  const uint32_t n = static_cast<uint32_t>(rows), gx = std::min<uint32_t>(n, 65535);
  SoftmaxPush p{n, static_cast<uint32_t>(D), mode};
  ctx.sequence().dispatch(
      ctx.device().kernel("softmax", {sg}),
      {vk::in(a.buffer()), vk::in(b.empty() ? ctx.dummy() : b.buffer()), vk::out(out.buffer())}, p,
      {gx, (n + gx - 1) / gx, 1}, {4.0 * a.numel(), 4.0 * a.numel() * (b.empty() ? 2 : 3)});
}

int64_t last_dim(const char* op, const Tensor& x) {
  check(x.rank() >= 1 && x.dim(-1) > 0,
        std::string(op) + ": input " + shape_str(x.shape()) + " has an empty last dim");
  return x.dim(-1);
}

}  // namespace

void softmax_forward_cpu(const float* x, int64_t rows, int64_t D, float* y) {
  for (int64_t r = 0; r < rows; ++r) {
    const float* xr = x + r * D;
    const float m = *std::max_element(xr, xr + D);
    double s = 0;
    for (int64_t i = 0; i < D; ++i) s += std::exp(double(xr[i]) - m);
    for (int64_t i = 0; i < D; ++i)
      y[r * D + i] = static_cast<float>(std::exp(double(xr[i]) - m) / s);
  }
}

void softmax_backward_cpu(const float* y, const float* dy, int64_t rows, int64_t D, float* dx) {
  for (int64_t r = 0; r < rows; ++r) {
    double s = 0;
    for (int64_t i = 0; i < D; ++i) s += double(y[r * D + i]) * dy[r * D + i];
    for (int64_t i = 0; i < D; ++i)
      dx[r * D + i] = static_cast<float>(y[r * D + i] * (dy[r * D + i] - s));
  }
}

void softmax_forward(Context& ctx, const Tensor& x, Tensor& y) {
  const int64_t D = last_dim("softmax", x);
  expect_shape("softmax", "output", y, x.shape());
  if (ctx.is_cpu()) return softmax_forward_cpu(x.data(), x.numel() / D, D, y.data());
  dispatch(ctx, 0, x, Tensor(), y);
}

void softmax_backward(Context& ctx, const Tensor& y, const Tensor& dy, Tensor& dx) {
  const int64_t D = last_dim("softmax_backward", y);
  expect_shape("softmax_backward", "dy", dy, y.shape());
  expect_shape("softmax_backward", "dx", dx, y.shape());
  if (ctx.is_cpu()) return softmax_backward_cpu(y.data(), dy.data(), y.numel() / D, D, dx.data());
  dispatch(ctx, 1, y, dy, dx);
}

}  // namespace casg
