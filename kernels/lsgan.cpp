#include "kernels/lsgan.hpp"

#include <algorithm>

#include "core/error.hpp"
#include "core/narrow.hpp"
#include "kernels/reduce.hpp"
#include "runtime/kernel.hpp"

namespace casg {
namespace {

// shaders/lsgan.comp's push constants.
struct LsganPush {
  uint32_t n, has_grad;
  float target, grad_scale;
};

}  // namespace

void lsgan_terms_cpu(const float* scores, int64_t n, float target, float grad_scale, float* term,
                     float* grad) {
  for (int64_t i = 0; i < n; ++i) {
    const float d = scores[i] - target;
    term[i] = d * d;
    if (grad) grad[i] += grad_scale * 2.0f * d;
  }
}

void lsgan_loss(Context& ctx, const Tensor& scores, float target, float weight, Tensor& loss,
                int64_t index, Tensor* grad) {
  const int64_t n = scores.numel();
  check(scores.rank() >= 1 && n > 0, "lsgan_loss: empty scores");
  check(index >= 0 && index < loss.numel(), "lsgan_loss: index outside the loss tensor");
  if (grad) expect_shape("lsgan_loss", "grad", *grad, scores.shape());
  const float scale = weight / float(n);
  Tensor term = ctx.zeros({n});
  if (ctx.is_cpu()) {
    lsgan_terms_cpu(scores.data(), n, target, scale, term.data(), grad ? grad->data() : nullptr);
  } else {
    const LsganPush push{to_u32(n, "lsgan_loss: n"), grad ? 1u : 0u, target, scale};
    const uint32_t groups = to_u32((n + 255) / 256, "lsgan_loss: workgroups");
    const uint32_t gx = std::min<uint32_t>(groups, 65535), gy = (groups + gx - 1) / gx;
    ctx.sequence().dispatch(ctx.device().kernel("lsgan"),
                            {vk::in(scores.buffer()), vk::out(term.buffer()),
                             grad ? vk::inout(grad->buffer()) : vk::out(ctx.dummy())},
                            push, {gx, gy, 1}, {4.0 * n, 12.0 * n});
  }
  reduce_sum(ctx, term, loss, index, scale, false, true);
}

}  // namespace casg
