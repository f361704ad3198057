#include "kernels/elementwise.hpp"

#include "core/error.hpp"
#include "kernels/activation.hpp"
#include "kernels/parallel.hpp"
#include "runtime/kernel.hpp"

namespace casg {
namespace detail {
namespace {

struct EltPush {
  uint32_t n, op, act;
  float alpha, beta;
  uint32_t x1_period;
};

void elementwise_cpu(EltOp op, Activation act, float alpha, float beta, const float* x0,
                     const float* x1, int64_t period, float* y, int64_t n) {
  parallel_blocks(n, [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) {
      const float b = x1 ? x1[period ? i % period : i] : 0.0f;
      switch (op) {
        case EltOp::activate:
          y[i] = activate_cpu(x0[i], act);
          break;
        case EltOp::activate_grad:
          y[i] = b * activate_grad_cpu(x0[i], act);
          break;
        case EltOp::axpby:
          y[i] = alpha * x0[i] + beta * b;
          break;
        case EltOp::mul:
          y[i] = x0[i] * b;
          break;
        case EltOp::scale:
          y[i] = alpha * x0[i] + beta;
          break;
      }
    }
  });
}

}  // namespace

void elementwise(Context& ctx, EltOp op, uint32_t act, float alpha, float beta, const Tensor& x0,
                 const Tensor& x1, Tensor& y) {
  const int64_t n = x0.numel();
  check(y.numel() == n, "elementwise: output has " + std::to_string(y.numel()) +
                            " elements, input " + std::to_string(n));
  const bool needs_x1 = op == EltOp::activate_grad || op == EltOp::axpby || op == EltOp::mul;
  check(!needs_x1 || (!x1.empty() && x1.numel() > 0 && n % x1.numel() == 0),
        "elementwise: second operand of " + std::to_string(x1.numel()) +
            " elements does not tile the first's " + std::to_string(n));
  const int64_t period = needs_x1 && x1.numel() != n ? x1.numel() : 0;
  if (n == 0) return;  // nothing to write (and a grid of 0 groups would divide by 0 below)
  if (ctx.is_cpu()) {
    elementwise_cpu(op, static_cast<Activation>(act), alpha, beta, x0.data(),
                    needs_x1 ? x1.data() : nullptr, period, y.data(), n);
    return;
  }
  const uint32_t groups = static_cast<uint32_t>((n + 255) / 256);
  const uint32_t gx = std::min<uint32_t>(groups, 65535), gy = (groups + gx - 1) / gx;
  EltPush push{static_cast<uint32_t>(n),     static_cast<uint32_t>(op), act, alpha, beta,
               static_cast<uint32_t>(period)};
  const vk::Buffer& b1 = needs_x1 ? x1.buffer() : ctx.dummy();
  ctx.sequence().dispatch(ctx.device().kernel("elementwise"),
                          {vk::in(x0.buffer()), vk::in(b1), vk::out(y.buffer())}, push, {gx, gy, 1},
                          {double(n), 4.0 * n * (needs_x1 ? 3 : 2)});
}

}  // namespace detail

using detail::EltOp;

void add(Context& ctx, const Tensor& x0, const Tensor& x1, Tensor& y) {
  detail::elementwise(ctx, EltOp::axpby, 0, 1.0f, 1.0f, x0, x1, y);
}
void axpby(Context& ctx, float alpha, const Tensor& x0, float beta, const Tensor& x1, Tensor& y) {
  detail::elementwise(ctx, EltOp::axpby, 0, alpha, beta, x0, x1, y);
}
void mul(Context& ctx, const Tensor& x0, const Tensor& x1, Tensor& y) {
  detail::elementwise(ctx, EltOp::mul, 0, 1.0f, 0.0f, x0, x1, y);
}
void scale(Context& ctx, const Tensor& x, float alpha, float beta, Tensor& y) {
  detail::elementwise(ctx, EltOp::scale, 0, alpha, beta, x, Tensor(), y);
}

}  // namespace casg
