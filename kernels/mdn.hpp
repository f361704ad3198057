#pragma once
// A mixture-density head (issue 30, 2 b): per item a mixture of K diagonal Gaussians over D
// dims, trained by its negative log-likelihood (shaders/mdn_nll.comp) and sampled at generation
// (shaders/mdn_sample.comp), with CPU references behind the same calls.
//
// A head row is [K logits | K·D means | K·D raw log-sigmas], component k's means and raw
// log-sigmas at K + k·D and K + K·D + k·D:
//   π = softmax(logits),  log σ = clamp(raw, log_sigma_min, log_sigma_max).
// The clamp is the variance's floor and ceiling. Its gradient is the clamp's own: 1 inside
// [min, max] (the ends included, as torch.clamp), 0 outside, so a raw log-sigma beyond a limit
// gets no gradient (the loss does not depend on it there).
#include <cstdint>

#include "kernels/context.hpp"

namespace casg {

// Floats in one item's head row.
constexpr int64_t mdn_head_width(int64_t K, int64_t D) { return K * (1 + 2 * D); }

struct MdnLimits {
  float log_sigma_min = -5.0f;  // σ ≥ 0.0067 (on unit-variance features)
  float log_sigma_max = 2.0f;   // σ ≤ 7.4
};

// loss [1] += weight · mean over the N rows of −log p(target_n | head_n), with
//   log p = logsumexp_k (log π_k + Σ_d log N(x_d; μ_kd, σ_kd)),
// both log-sum-exps taken from their maximum, so extreme logits or a target far from every
// component give a finite loss (while |x − μ| / σ stays below ~1e19). With dhead, dhead [N, W]
// += d loss / d head: with r_k the posterior of component k and z = (x − μ) / σ,
//   d/d logit_k = w/N (π_k − r_k),  d/d μ = −w/N r_k z / σ,  d/d raw = w/N r_k (1 − z²) inside
//   the limits (0 outside).
// head [N, W = mdn_head_width(K, D)], target [N, D].
void mdn_nll(Context& ctx, const Tensor& head, const Tensor& target, int64_t K,
             const MdnLimits& limits, float weight, Tensor& loss, Tensor* dhead);

// out [B, D]: one draw per item from its mixture, in a recorded submission (record many frames,
// then run once). keys [B, 4] from philox_keys (kernels/philox.hpp). temperature 0: the most
// likely component's mean (the first largest logit). temperature T > 0: component k drawn from
// softmax(logits / T) with one uniform (counter {frame, 0, stream, mdn_component}), then
// x_d = μ_kd + T σ_kd ε_d, ε_d the normal d % 4 of block d / 4 (counter {frame, d / 4, stream,
// mdn_normal}).
void mdn_sample(Context& ctx, const Tensor& head, const Tensor& keys, int64_t K,
                const MdnLimits& limits, uint32_t frame, float temperature, Tensor& out);

// The references. mdn_nll_cpu returns the mean over rows of −log p (not weighted) and, when
// dhead is given, adds scale · d(Σ_n −log p_n)/d head to it.
double mdn_nll_cpu(const float* head, const float* target, int64_t N, int64_t K, int64_t D,
                   const MdnLimits& limits, float scale, float* dhead);
void mdn_sample_cpu(const float* head, const float* keys, int64_t B, int64_t K, int64_t D,
                    const MdnLimits& limits, uint32_t frame, float temperature, float* out);

}  // namespace casg
