#pragma once
// Optimizer: Adam / AdamW / RAdam as one kernel per parameter tensor (shaders/adam.comp),
// exponential learning-rate decay, and global-norm gradient clipping that stays on the device (the
// norm² is reduced into a device value and the clip coefficient is computed and applied by kernels:
// no host round trip, so a whole training step can be one submission).
//
// ParamSet lists every trainable tensor with its gradient and Adam state; the training loop
// zeroes the gradients, runs the backward (which accumulates into them), clips, and steps.
#include <map>
#include <string>
#include <vector>

#include "kernels/context.hpp"

namespace casg::train {

struct Param {
  std::string name;
  Tensor param, grad;  // same shape; grad is accumulated into by the backward passes
  Tensor m, v;         // Adam moments, allocated by ParamSet::add
};

class ParamSet {
 public:
  // Registers a parameter; names must be unique. m and v start at zero.
  void add(Context& ctx, const std::string& name, const Tensor& param, const Tensor& grad);
  std::vector<Param>& params() { return params_; }
  const std::vector<Param>& params() const { return params_; }
  const Param& get(const std::string& name) const;
  int64_t numel() const;  // total parameter count

  void zero_grads(Context& ctx);
  // Scales every gradient by min(1, max_norm / (‖g‖ + 1e-6)), ‖g‖ the global L2 norm over all
  // gradients (clip_grad_norm_). Returns a [2] device tensor: coefficient | norm² (pre-clip),
  // valid after the recorded work runs.
  Tensor clip_grad_norm(Context& ctx, float max_norm);
  // The global gradient norm² into a [1] tensor, without clipping.
  Tensor grad_norm_squared(Context& ctx);

 private:
  std::vector<Param> params_;
};

struct AdamConfig {
  float lr = 1e-3f;
  float beta1 = 0.9f, beta2 = 0.999f, eps = 1e-8f;
  float weight_decay = 0.0f;
  bool decoupled = false;  // false: Adam (L2 added to g), true: AdamW (decoupled decay)
  // RAdam (Liu et al. 2020, "On the Variance of the Adaptive Learning Rate"), as ZeroEGGS'
  // ZEGGS/optimizers.py: the adaptive step times the variance rectification once the SMA
  // length ρ_t reaches 5, plain momentum (m / bc1) before it (adam_step).
  bool rectified = false;
  float lr_gamma = 1.0f;    // exponential decay: lr · gamma^floor(step / decay_every)
  int64_t decay_every = 1;  // steps per decay (e.g. the steps of one epoch; paper: 0.995)
  float clip_norm = 0.0f;   // > 0: clip the global gradient norm before each step
};

class Adam {
 public:
  explicit Adam(AdamConfig config = {}) : cfg_(config) {}
  const AdamConfig& config() const { return cfg_; }
  int64_t step_count() const { return step_; }
  // The learning rate step number `step` (0-based) uses.
  float learning_rate(int64_t step) const;
  // One update of every parameter (clipping first when config().clip_norm > 0); recorded into
  // the context's sequence like any op. Returns the clip tensor (coefficient | norm²) when
  // clipping, else an empty tensor.
  Tensor step(Context& ctx, ParamSet& params);

  // Optimizer state: "<name>.m", "<name>.v" per parameter and "step" ({float(step)}).
  std::map<std::string, std::vector<float>> state(Context& ctx, const ParamSet& params) const;
  void load_state(Context& ctx, ParamSet& params,
                  const std::map<std::string, std::vector<float>>& state);

 private:
  AdamConfig cfg_;
  int64_t step_ = 0;
};

// Step t's scalars (t ≥ 1), the one home of each rule's arithmetic: every element moves by
//   param −= k · m / (sqrt(v) / v_div + eps)      or, with momentum_only, param −= k · m
//   Adam:  k = lr / bc1, v_div = sqrt(bc2)        (bc_i = 1 − β_i^t; PyTorch's order)
//   RAdam: ρ_∞ = 2 / (1 − β2) − 1, ρ_t = ρ_∞ − 2 t β2^t / bc2; if ρ_t ≥ 5:
//          k = lr · sqrt(bc2 (ρ_t − 4)(ρ_t − 2) ρ_∞ / ((ρ_∞ − 4)(ρ_∞ − 2) ρ_t)) / bc1, v_div = 1;
//          else momentum_only with k = lr / bc1
struct AdamStep {
  float k = 0, v_div = 1;
  bool momentum_only = false;
};
AdamStep adam_step(const AdamConfig& cfg, float lr, int64_t t);

// The update of one element by the kernel's formula (CPU reference and tests).
void adam_update_cpu(float* param, const float* grad, float* m, float* v, int64_t n,
                     const AdamConfig& cfg, float lr, int64_t t, float grad_scale = 1.0f);

}  // namespace casg::train
