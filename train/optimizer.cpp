#include "train/optimizer.hpp"

#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "core/narrow.hpp"
#include "kernels/parallel.hpp"
#include "kernels/reduce.hpp"
#include "runtime/kernel.hpp"

namespace casg::train {
namespace {

constexpr uint32_t kClip = 1, kDecoupled = 2, kMomentumOnly = 4;
enum Mode : uint32_t { kAdam = 0, kScale = 1, kZero = 2, kCoef = 3 };

struct AdamPush {
  uint32_t n, mode, flags;
  float lr, b1, b2, eps, wd, k, v_div, max_norm;
};

// One adam.comp dispatch, on the variant whose declarations match the mode; absent tensors
// bind `coef` as unused.
void dispatch(Context& ctx, const AdamPush& push, const Tensor* param, const Tensor* grad,
              const Tensor* m, const Tensor* v, const Tensor& coef) {
  const uint32_t groups =
      std::max<uint32_t>(1, to_u32((int64_t(push.n) + 255) / 256, "optimizer: workgroups"));
  const uint32_t gx = std::min<uint32_t>(groups, 65535), gy = (groups + gx - 1) / gx;
  auto arg = [&](const Tensor* t, bool write) {
    if (!t) return vk::unused(coef.buffer());
    return write ? vk::inout(t->buffer()) : vk::in(t->buffer());
  };
  const bool adam = push.mode == kAdam, grads = push.mode == kScale || push.mode == kZero;
  const char* kernel = adam ? "adam_update" : grads ? "adam_grads" : "adam";
  ctx.sequence().dispatch(ctx.device().kernel(kernel),
                          {arg(param, adam), arg(grad, grads), arg(m, adam), arg(v, adam),
                           push.mode == kCoef ? vk::inout(coef.buffer()) : vk::in(coef.buffer())},
                          push, {gx, gy, 1}, {12.0 * push.n, 4.0 * push.n * (adam ? 7 : 2)});
}

}  // namespace

AdamStep adam_step(const AdamConfig& cfg, float lr, int64_t t) {
  const double bc1 = 1.0 - std::pow(double(cfg.beta1), double(t));
  const double bc2 = 1.0 - std::pow(double(cfg.beta2), double(t));
  if (!cfg.rectified) return {float(lr / bc1), float(std::sqrt(bc2)), false};
  const double rho_inf = 2.0 / (1.0 - cfg.beta2) - 1.0;
  const double rho = rho_inf - 2.0 * double(t) * std::pow(double(cfg.beta2), double(t)) / bc2;
  if (rho < 5.0) return {float(lr / bc1), 1.0f, true};
  const double rect =
      (rho - 4.0) * (rho - 2.0) * rho_inf / ((rho_inf - 4.0) * (rho_inf - 2.0) * rho);
  return {float(lr * std::sqrt(bc2 * rect) / bc1), 1.0f, false};
}

void adam_update_cpu(float* param, const float* grad, float* m, float* v, int64_t n,
                     const AdamConfig& cfg, float lr, int64_t t, float grad_scale) {
  const AdamStep s = adam_step(cfg, lr, t);
  parallel_blocks(n, [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) {
      float g = grad[i] * grad_scale;
      float w = param[i];
      if (!cfg.decoupled)
        g += cfg.weight_decay * w;
      else
        w *= 1.0f - lr * cfg.weight_decay;
      const float mi = cfg.beta1 * m[i] + (1.0f - cfg.beta1) * g;
      const float vi = cfg.beta2 * v[i] + (1.0f - cfg.beta2) * g * g;
      m[i] = mi;
      v[i] = vi;
      param[i] =
          s.momentum_only ? w - s.k * mi : w - s.k * mi / (std::sqrt(vi) / s.v_div + cfg.eps);
    }
  });
}

void ParamSet::add(Context& ctx, const std::string& name, const Tensor& param, const Tensor& grad) {
  check(param.shape() == grad.shape(), "ParamSet: " + name + "'s gradient has shape " +
                                           shape_str(grad.shape()) + ", its parameter " +
                                           shape_str(param.shape()));
  for (const Param& p : params_) check(p.name != name, "ParamSet: duplicate parameter " + name);
  params_.push_back({name, param, grad, ctx.zeros(param.shape()), ctx.zeros(param.shape())});
}

const Param& ParamSet::get(const std::string& name) const {
  for (const Param& p : params_)
    if (p.name == name) return p;
  fail("ParamSet: no parameter " + name);
}

int64_t ParamSet::numel() const {
  int64_t n = 0;
  for (const Param& p : params_) n += p.param.numel();
  return n;
}

void ParamSet::zero_grads(Context& ctx) {
  if (ctx.is_cpu()) {
    for (Param& p : params_) std::fill(p.grad.data(), p.grad.data() + p.grad.numel(), 0.0f);
    return;
  }
  for (Param& p : params_) {
    if (p.grad.numel() == 0) continue;
    AdamPush push{
        to_u32(p.grad.numel(), "optimizer: gradient size"), kZero, 0, 0, 0, 0, 0, 0, 1, 1, 0};
    dispatch(ctx, push, nullptr, &p.grad, nullptr, nullptr, p.grad);
  }
}

Tensor ParamSet::grad_norm_squared(Context& ctx) {
  Tensor out = ctx.zeros({1});
  std::vector<const Tensor*> gs;
  for (const Param& p : params_) gs.push_back(&p.grad);
  sum_of_squares(ctx, gs, out);
  return out;
}

Tensor ParamSet::clip_grad_norm(Context& ctx, float max_norm) {
  check(max_norm > 0, "clip_grad_norm: max_norm must be positive");
  Tensor coef = ctx.zeros({2});
  std::vector<const Tensor*> gs;
  for (const Param& p : params_) gs.push_back(&p.grad);
  sum_of_squares(ctx, gs, coef, 1);
  if (ctx.is_cpu()) {
    float* c = coef.data();
    const float k = c[0] = std::min(1.0f, max_norm / (std::sqrt(c[1]) + 1e-6f));
    for (Param& p : params_) {
      float* g = p.grad.data();
      parallel_blocks(p.grad.numel(), [&](int64_t begin, int64_t end) {
        for (int64_t i = begin; i < end; ++i) g[i] *= k;
      });
    }
    return coef;
  }
  AdamPush cp{1, kCoef, 0, 0, 0, 0, 0, 0, 1, 1, max_norm};
  dispatch(ctx, cp, nullptr, nullptr, nullptr, nullptr, coef);
  for (Param& p : params_) {
    if (p.grad.numel() == 0) continue;
    AdamPush push{
        to_u32(p.grad.numel(), "optimizer: gradient size"), kScale, 0, 0, 0, 0, 0, 0, 1, 1, 0};
    dispatch(ctx, push, nullptr, &p.grad, nullptr, nullptr, coef);
  }
  return coef;
}

float Adam::learning_rate(int64_t step) const {
  const int64_t every = std::max<int64_t>(1, cfg_.decay_every);
  return cfg_.lr * static_cast<float>(std::pow(double(cfg_.lr_gamma), double(step / every)));
}

Tensor Adam::step(Context& ctx, ParamSet& params) {
  Tensor clip;
  if (cfg_.clip_norm > 0) clip = params.clip_grad_norm(ctx, cfg_.clip_norm);
  const float lr = learning_rate(step_);
  ++step_;
  const AdamStep s = adam_step(cfg_, lr, step_);
  const uint32_t flags =
      (cfg_.decoupled ? kDecoupled : 0u) | (s.momentum_only ? kMomentumOnly : 0u);
  Tensor coef;  // bound but unused (no CLIP flag: clipping already scaled the grads)
  if (!ctx.is_cpu()) coef = clip.empty() ? ctx.zeros({2}) : clip;
  for (Param& p : params.params()) {
    const int64_t n = p.param.numel();
    if (n == 0) continue;
    if (ctx.is_cpu()) {
      adam_update_cpu(p.param.data(), p.grad.data(), p.m.data(), p.v.data(), n, cfg_, lr, step_);
      continue;
    }
    AdamPush push{to_u32(n, "optimizer: n"), kAdam, flags,   lr, cfg_.beta1, cfg_.beta2, cfg_.eps,
                  cfg_.weight_decay,         s.k,   s.v_div, 0};
    dispatch(ctx, push, &p.param, &p.grad, &p.m, &p.v, coef);
  }
  return clip;
}

std::map<std::string, std::vector<float>> Adam::state(Context& ctx, const ParamSet& params) const {
  std::map<std::string, std::vector<float>> s;
  for (const Param& p : params.params()) {
    s[p.name + ".m"] = ctx.read(p.m);
    s[p.name + ".v"] = ctx.read(p.v);
  }
  s["step"] = {static_cast<float>(step_)};
  return s;
}

void Adam::load_state(Context& ctx, ParamSet& params,
                      const std::map<std::string, std::vector<float>>& state) {
  auto it = state.find("step");
  check(it != state.end() && it->second.size() == 1, "Adam::load_state: no step in the state");
  for (Param& p : params.params())
    for (auto [suffix, t] : {std::pair<const char*, Tensor*>{".m", &p.m}, {".v", &p.v}}) {
      auto e = state.find(p.name + suffix);
      check(e != state.end(), "Adam::load_state: no " + p.name + suffix + " in the state");
      check(int64_t(e->second.size()) == t->numel(),
            "Adam::load_state: " + p.name + suffix + " has " + std::to_string(e->second.size()) +
                " values, expected " + std::to_string(t->numel()));
      ctx.write(*t, e->second.data());
    }
  step_ = static_cast<int64_t>(it->second[0]);
}

}  // namespace casg::train
