#include "train/losses.hpp"

#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "core/narrow.hpp"
#include "kernels/parallel.hpp"
#include "kernels/reduce.hpp"
#include "runtime/kernel.hpp"

namespace casg::train {
namespace {

constexpr uint32_t kHasW = 1, kHasGrad = 2, kAccumulate = 4;
enum Mode : uint32_t { kMse = 0, kL1 = 1, kKl = 2, kAccel = 3, kVelocity = 4 };

struct LossPush {
  uint32_t n, D, mode, flags, inner, T, S;
  float scale;
};

struct CosinePush {
  uint32_t rows, D, flags;
  float scale, eps;
};

float sgn(float v) { return v > 0.0f ? 1.0f : (v < 0.0f ? -1.0f : 0.0f); }

void check_common(const char* op, const Tensor& pred, const Tensor* target, const Tensor* grad,
                  const LossOptions& opt, const Tensor& value) {
  check(pred.rank() >= 1 && pred.numel() > 0, std::string(op) + ": empty input");
  if (target) expect_shape(op, "target", *target, pred.shape());
  if (grad) expect_shape(op, "grad", *grad, pred.shape());
  if (opt.weights) expect_shape(op, "weights", *opt.weights, {pred.dim(-1)});
  check(opt.value_index >= 0 && opt.value_index < value.numel(),
        std::string(op) + ": value_index outside the value tensor");
}

// CPU reference of loss.comp: fills term[n] and grad like the shader (float arithmetic).
void loss_cpu(Mode mode, const float* pr, const float* tg, const float* w, int64_t D, int64_t n,
              int64_t inner, int64_t T, int64_t S, float scale, float* term, float* grad,
              bool acc) {
  auto put = [&](int64_t i, float g) {
    if (grad) grad[i] = acc ? grad[i] + g : g;
  };
  auto err = [&](int64_t c) {
    const float ap = pr[c + inner] - 2.0f * pr[c] + pr[c - inner];
    const float at = tg[c + inner] - 2.0f * tg[c] + tg[c - inner];
    return ap - at;
  };
  auto verr = [&](int64_t c) { return (pr[c + inner] - pr[c]) - (tg[c + inner] - tg[c]); };
  // Element i writes term[i] and the gradient of its own inputs only: the blocks are independent.
  auto one = [&](int64_t i) {
    const float wi = w ? w[i % D] : 1.0f;
    if (mode == kMse) {
      const float d = pr[i] - tg[i];
      term[i] = wi * d * d;
      put(i, 2.0f * scale * wi * d);
    } else if (mode == kL1) {
      const float d = pr[i] - tg[i];
      term[i] = wi * std::abs(d);
      put(i, scale * wi * sgn(d));
    } else if (mode == kKl) {
      const int64_t b = i / S, s = i % S, im = b * 2 * S + s, il = im + S;
      const float mu = pr[im], lv = pr[il], e = std::exp(lv);
      term[i] = 0.5f * (mu * mu + e - 1.0f - lv);
      put(im, scale * mu);
      put(il, scale * 0.5f * (e - 1.0f));
    } else if (mode == kVelocity) {
      const int64_t t = (i / inner) % T;
      term[i] = t + 2 <= T ? wi * std::abs(verr(i)) : 0.0f;
      float g = 0.0f;
      if (t >= 1) g += sgn(verr(i - inner));
      if (t + 2 <= T) g -= sgn(verr(i));
      put(i, scale * wi * g);
    } else {
      const int64_t t = (i / inner) % T;
      term[i] = (t >= 1 && t + 2 <= T) ? wi * std::abs(err(i)) : 0.0f;
      float g = 0.0f;
      if (t >= 2 && t <= T - 1) g += sgn(err(i - inner));
      if (t >= 1 && t + 2 <= T) g -= 2.0f * sgn(err(i));
      if (t + 3 <= T) g += sgn(err(i + inner));
      put(i, scale * wi * g);
    }
  };
  parallel_blocks(n, [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) one(i);
  });
}

// One loss.comp pass + the reduction of its terms into value.
void run_loss(Context& ctx, Mode mode, const Tensor& pred, const Tensor* target, int64_t n,
              int64_t inner, int64_t T, int64_t S, float grad_scale, float value_scale,
              Tensor& value, Tensor* grad, const LossOptions& opt) {
  const int64_t D = pred.dim(-1);
  Tensor term = ctx.zeros({n});
  if (ctx.is_cpu()) {
    loss_cpu(mode, pred.data(), target ? target->data() : nullptr,
             opt.weights ? opt.weights->data() : nullptr, D, n, inner, T, S, grad_scale,
             term.data(), grad ? grad->data() : nullptr, opt.accumulate);
  } else {
    const uint32_t flags =
        (opt.weights ? kHasW : 0) | (grad ? kHasGrad : 0) | (opt.accumulate ? kAccumulate : 0);
    LossPush push{
        to_u32(n, "loss: n"), to_u32(D, "loss: D"), mode,      flags, to_u32(inner, "loss: inner"),
        to_u32(T, "loss: T"), to_u32(S, "loss: S"), grad_scale};
    const uint32_t groups = to_u32((n + 255) / 256, "loss: workgroups");
    const uint32_t gx = std::min<uint32_t>(groups, 65535), gy = (groups + gx - 1) / gx;
    const vk::Buffer& dummy = ctx.dummy();
    ctx.sequence().dispatch(
        ctx.device().kernel("loss"),
        {vk::in(pred.buffer()), vk::in(target ? target->buffer() : dummy),
         vk::in(opt.weights ? opt.weights->buffer() : dummy), vk::out(term.buffer()),
         grad ? (opt.accumulate ? vk::inout(grad->buffer()) : vk::out(grad->buffer()))
              : vk::out(dummy)},
        push, {gx, gy, 1}, {8.0 * n, 4.0 * n * 4});
  }
  reduce_sum(ctx, term, value, opt.value_index, value_scale, false, opt.accumulate_value);
}

}  // namespace

void mse_loss(Context& ctx, const Tensor& pred, const Tensor& target, Tensor& value, Tensor* grad,
              const LossOptions& opt) {
  check_common("mse_loss", pred, &target, grad, opt, value);
  const int64_t n = pred.numel();
  const float s = opt.scale / float(n);
  run_loss(ctx, kMse, pred, &target, n, 1, 1, 1, s, s, value, grad, opt);
}

void l1_loss(Context& ctx, const Tensor& pred, const Tensor& target, Tensor& value, Tensor* grad,
             const LossOptions& opt) {
  check_common("l1_loss", pred, &target, grad, opt, value);
  const int64_t n = pred.numel();
  const float s = opt.scale / float(n);
  run_loss(ctx, kL1, pred, &target, n, 1, 1, 1, s, s, value, grad, opt);
}

void kl_loss(Context& ctx, const Tensor& stats, Tensor& value, Tensor* grad,
             const LossOptions& opt) {
  check_common("kl_loss", stats, nullptr, grad, opt, value);
  check(
      stats.rank() == 2 && stats.dim(1) % 2 == 0,
      "kl_loss: stats has shape " + shape_str(stats.shape()) + ", expected [B, 2S] (mu | logvar)");
  check(!opt.weights, "kl_loss: per-feature weights are not supported");
  const int64_t B = stats.dim(0), S = stats.dim(1) / 2;
  const float s = opt.scale / float(B);
  run_loss(ctx, kKl, stats, nullptr, B * S, 1, 1, S, s, s, value, grad, opt);
}

namespace {

// The difference losses: order-th differences along time (order 1 velocity, 2 acceleration),
// averaged over the centres that have them.
void time_difference_loss(const char* op, Mode mode, int64_t order, Context& ctx,
                          const Tensor& pred, const Tensor& target, bool time_major, Tensor& value,
                          Tensor* grad, const LossOptions& opt) {
  check_common(op, pred, &target, grad, opt, value);
  check(pred.rank() == 3, std::string(op) + ": pred has shape " + shape_str(pred.shape()) +
                              ", expected [B, T, D] or [T, B, D]");
  const int64_t T = time_major ? pred.dim(0) : pred.dim(1);
  const int64_t inner = time_major ? pred.dim(1) * pred.dim(2) : pred.dim(2);
  check(T > order, std::string(op) + ": needs at least " + std::to_string(order + 1) +
                       " frames, got " + std::to_string(T));
  const int64_t n = pred.numel(), count = (n / (T * inner)) * (T - order) * inner;
  const float s = opt.scale / float(count);
  run_loss(ctx, mode, pred, &target, n, inner, T, 1, s, s, value, grad, opt);
}

}  // namespace

void accel_l1_loss(Context& ctx, const Tensor& pred, const Tensor& target, bool time_major,
                   Tensor& value, Tensor* grad, const LossOptions& opt) {
  time_difference_loss("accel_l1_loss", kAccel, 2, ctx, pred, target, time_major, value, grad, opt);
}

void velocity_l1_loss(Context& ctx, const Tensor& pred, const Tensor& target, bool time_major,
                      Tensor& value, Tensor* grad, const LossOptions& opt) {
  time_difference_loss("velocity_l1_loss", kVelocity, 1, ctx, pred, target, time_major, value, grad,
                       opt);
}

void cosine_loss(Context& ctx, const Tensor& pred, const Tensor& target, Tensor& value,
                 Tensor* grad, const LossOptions& opt, float eps) {
  check_common("cosine_loss", pred, &target, grad, opt, value);
  check(!opt.weights, "cosine_loss: per-feature weights are not supported");
  const int64_t D = pred.dim(-1), rows = pred.numel() / D;
  const float s = opt.scale / float(rows);
  Tensor term = ctx.zeros({rows});
  if (ctx.is_cpu()) {
    const float* P = pred.data();
    const float* Tg = target.data();
    for (int64_t r = 0; r < rows; ++r) {
      double pt = 0, pp = 0, tt = 0;
      for (int64_t i = 0; i < D; ++i) {
        const double a = P[r * D + i], b = Tg[r * D + i];
        pt += a * b;
        pp += a * a;
        tt += b * b;
      }
      const double lp = std::sqrt(pp), lt = std::sqrt(tt);
      const double np = std::max(lp, double(eps)), nt = std::max(lt, double(eps));
      const double c = pt / (np * nt);
      term.data()[r] = static_cast<float>(1.0 - c);
      if (!grad) continue;
      const double kp = lp > eps ? c / (lp * lp) : 0.0;
      for (int64_t i = 0; i < D; ++i) {
        const float g = static_cast<float>(s * (kp * P[r * D + i] - Tg[r * D + i] / (np * nt)));
        float& o = grad->data()[r * D + i];
        o = opt.accumulate ? o + g : g;
      }
    }
  } else {
    const uint32_t flags = (grad ? kHasGrad : 0) | (opt.accumulate ? kAccumulate : 0);
    CosinePush push{to_u32(rows, "loss: rows"), to_u32(D, "loss: D"), flags, s, eps};
    const uint32_t gx = std::min<uint32_t>(to_u32(rows, "loss: rows"), 65535),
                   gy = (to_u32(rows, "loss: rows") + gx - 1) / gx;
    ctx.sequence().dispatch(
        ctx.device().kernel("cosine_loss"),
        {vk::in(pred.buffer()), vk::in(target.buffer()), vk::out(term.buffer()),
         grad ? (opt.accumulate ? vk::inout(grad->buffer()) : vk::out(grad->buffer()))
              : vk::out(ctx.dummy())},
        push, {gx, gy, 1}, {8.0 * rows * D, 12.0 * rows * D});
  }
  reduce_sum(ctx, term, value, opt.value_index, s, false, opt.accumulate_value);
}

std::vector<float> feature_weights(const motion::FeatureLayout& layout,
                                   const std::map<std::string, float>& by_group, float other) {
  std::vector<float> w(static_cast<size_t>(layout.dims), other);
  for (const motion::FeatureGroup& g : layout.groups()) {
    auto it = by_group.find(g.name);
    if (it == by_group.end()) continue;
    std::fill(w.begin() + g.offset, w.begin() + g.offset + g.size, it->second);
  }
  return w;
}

std::vector<float> feature_weights(const motion::FeatureLayout& layout, const GroupWeights& gw) {
  return feature_weights(layout,
                         {{"root_position", gw.lambda_p},
                          {"positions", gw.lambda_p},
                          {"root_rotation", gw.lambda_r},
                          {"rotations", gw.lambda_r},
                          {"root_velocity", gw.lambda_vp},
                          {"velocities", gw.lambda_vp},
                          {"root_angular_velocity", gw.lambda_vr},
                          {"angular_velocities", gw.lambda_vr}},
                         1.0f);
}

}  // namespace casg::train
