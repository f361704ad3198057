#pragma once
// Training losses. Each writes its value, already multiplied by `scale` (the config's lambda),
// into value[value_index] on the device (a 1-float or few-float tensor; ctx.read it when needed),
// and d(value)/d(input) into grad (overwritten, or added with accumulate, so several terms on one
// prediction share one gradient tensor). Reductions are deterministic (kernels/reduce.hpp).
//
//   mse:    scale / N Σ_i w[i % D] (p_i − t_i)²       (N = numel, D = last dim; w optional)
//   l1:     scale / N Σ_i w[i % D] |p_i − t_i|        (d|x|/dx at 0 is 0)
//   cosine: scale / rows Σ_r (1 − cos(p_r, t_r)), rows of the last dim, cos = p·t /
//           (max(‖p‖, eps) max(‖t‖, eps)); the gradient is w.r.t. p only
//   kl:     KL(N(mu, exp(logvar)) ‖ N(0, I)), stats [B, 2S] = mu | logvar (reparameterize's
//           layout): scale / B Σ_b Σ_s ½ (mu² + exp(logvar) − 1 − logvar): mean over the batch,
//           sum over the latent dims (the VAE convention); grad has stats' shape
//   accel_l1: acceleration MAE along time, a_t = x_{t+1} − 2 x_t + x_{t−1} for 1 ≤ t ≤ T − 2
//           (no 1/dt²: fold it into scale), scale / (outer (T − 2) inner) Σ w |a_p − a_t|;
//           x is [B, T, D] (time_major = false) or [T, B, D] (time_major = true)
//   velocity_l1: the same for first differences, v_t = x_{t+1} − x_t for 0 ≤ t ≤ T − 2 (no 1/dt),
//           scale / (outer (T − 1) inner) Σ w |v_p − v_t|
// Weights w are one float per feature of the last dim, e.g. from feature_weights().
#include <map>
#include <string>
#include <vector>

#include "kernels/context.hpp"
#include "motion/features.hpp"

namespace casg::train {

struct LossOptions {
  float scale = 1.0f;               // lambda
  const Tensor* weights = nullptr;  // [D] per-feature weights, or null (all 1)
  bool accumulate = false;          // grad += instead of grad =
  int64_t value_index = 0;          // where in `value` the loss goes
  bool accumulate_value = false;    // value[value_index] += instead of =
};

// grad may be null (value only).
void mse_loss(Context& ctx, const Tensor& pred, const Tensor& target, Tensor& value, Tensor* grad,
              const LossOptions& opt = {});
void l1_loss(Context& ctx, const Tensor& pred, const Tensor& target, Tensor& value, Tensor* grad,
             const LossOptions& opt = {});
void cosine_loss(Context& ctx, const Tensor& pred, const Tensor& target, Tensor& value,
                 Tensor* grad, const LossOptions& opt = {}, float eps = 1e-8f);
void kl_loss(Context& ctx, const Tensor& stats, Tensor& value, Tensor* grad,
             const LossOptions& opt = {});
void accel_l1_loss(Context& ctx, const Tensor& pred, const Tensor& target, bool time_major,
                   Tensor& value, Tensor* grad, const LossOptions& opt = {});
void velocity_l1_loss(Context& ctx, const Tensor& pred, const Tensor& target, bool time_major,
                      Tensor& value, Tensor* grad, const LossOptions& opt = {});

// The paper's per-group loss weights over the motion features.
struct GroupWeights {
  float lambda_p = 1.0f;   // positions (and root_position)
  float lambda_r = 1.0f;   // rotations (and root_rotation)
  float lambda_vp = 1.0f;  // velocities (and root_velocity)
  float lambda_vr = 1.0f;  // angular_velocities (and root_angular_velocity)
};
// One weight per feature of `layout`, each group's lambda over its span.
std::vector<float> feature_weights(const motion::FeatureLayout& layout, const GroupWeights& w);
// Generic form: group name -> weight; groups not named get `other`.
std::vector<float> feature_weights(const motion::FeatureLayout& layout,
                                   const std::map<std::string, float>& by_group,
                                   float other = 1.0f);

}  // namespace casg::train
