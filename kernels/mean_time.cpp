#include "kernels/mean_time.hpp"

#include <algorithm>

#include "core/error.hpp"
#include "runtime/kernel.hpp"

namespace casg {
namespace {

// shaders/mean_time.comp's push constants.
struct MeanTimePush {
  uint32_t n, T, C, mode;
};

// mode 0: the mean of src [B, T, C] into dst [B, C]; mode 1: its backward, src [B, C] into dst
// [B, T, C].
void dispatch(Context& ctx, uint32_t mode, const Tensor& src, Tensor& dst, int64_t B, int64_t T,
              int64_t C) {
  const int64_t n = dst.numel();
  if (n == 0) return;
  check(src.numel() <= INT32_MAX && n <= INT32_MAX, "mean_time: tensor too large");
  const MeanTimePush p{static_cast<uint32_t>(n), static_cast<uint32_t>(T), static_cast<uint32_t>(C),
                       mode};
  const uint32_t groups = static_cast<uint32_t>((n + 63) / 64);
  const uint32_t gx = std::min<uint32_t>(groups, 65535), gy = (groups + gx - 1) / gx;
  ctx.sequence().dispatch(ctx.device().kernel("mean_time"),
                          {vk::in(src.buffer()), vk::out(dst.buffer())}, p, {gx, gy, 1},
                          {double(B * T * C), 4.0 * (src.numel() + n)});
}

void check_shapes(const char* op, const Tensor& full, const Tensor& pooled) {
  check(full.rank() == 3, std::string(op) + ": " + shape_str(full.shape()) + " is not [B, T, C]");
  check(full.dim(1) >= 1, std::string(op) + ": empty time axis");
  expect_shape(op, "pooled", pooled, {full.dim(0), full.dim(2)});
}

}  // namespace

void mean_time_forward_cpu(const float* x, int64_t B, int64_t T, int64_t C, float* y) {
  for (int64_t b = 0; b < B; ++b)
    for (int64_t c = 0; c < C; ++c) {
      double s = 0;
      for (int64_t t = 0; t < T; ++t) s += x[(b * T + t) * C + c];
      y[b * C + c] = static_cast<float>(s / T);
    }
}

void mean_time_backward_cpu(const float* dy, int64_t B, int64_t T, int64_t C, float* dx) {
  for (int64_t b = 0; b < B; ++b)
    for (int64_t t = 0; t < T; ++t)
      for (int64_t c = 0; c < C; ++c) dx[(b * T + t) * C + c] = dy[b * C + c] / float(T);
}

void mean_time_forward(Context& ctx, const Tensor& x, Tensor& y) {
  check_shapes("mean_time", x, y);
  const int64_t B = x.dim(0), T = x.dim(1), C = x.dim(2);
  if (ctx.is_cpu()) return mean_time_forward_cpu(x.data(), B, T, C, y.data());
  dispatch(ctx, 0, x, y, B, T, C);
}

void mean_time_backward(Context& ctx, const Tensor& dy, Tensor& dx) {
  check_shapes("mean_time_backward", dx, dy);
  const int64_t B = dx.dim(0), T = dx.dim(1), C = dx.dim(2);
  if (ctx.is_cpu()) return mean_time_backward_cpu(dy.data(), B, T, C, dx.data());
  dispatch(ctx, 1, dy, dx, B, T, C);
}

}  // namespace casg
