#version 450
// mdn_nll (kernels/mdn.hpp) in three passes, one variant each:
//   mdn_nll:       one lane per (row n, component k): density[n, k] = log π_k + Σ_d log N(x_d;
//                  μ_kd, σ_kd), log π from the logits' log-sum-exp taken from their maximum.
//   mdn_nll_rows:  (-DROWS) one lane per row: rows[n] = −logsumexp_k density[n, k] = −log p.
//   mdn_nll_grad:  (-DGRAD) one lane per head element: dhead += p.scale · d(−log p_n)/d head,
//                  with r_k = exp(density[n, k] + rows[n]) the posterior of component k.
// The CPU reference computes the same in double.
#extension GL_GOOGLE_include_directive : require
#include "mdn.glsl"
layout(local_size_x = 64) in;

layout(push_constant) uniform Push {
  uint N, K, D;
  float log_sigma_min, log_sigma_max, scale;
}
p;

const float kHalfLog2Pi = 0.918938533204673;

#if defined(ROWS)
layout(std430, binding = 0) readonly buffer Density_ { float density[]; };
layout(std430, binding = 1) writeonly buffer Rows_ { float rows[]; };
#else
layout(std430, binding = 0) readonly buffer Head_ { float head[]; };
layout(std430, binding = 1) readonly buffer Target_ { float target[]; };
#if defined(GRAD)
layout(std430, binding = 2) readonly buffer Density_ { float density[]; };
layout(std430, binding = 3) readonly buffer Rows_ { float rows[]; };
layout(std430, binding = 4) buffer DHead_ { float dhead[]; };
#else
layout(std430, binding = 2) writeonly buffer Density_ { float density[]; };
#endif

// log Σ_k exp(logit_k) of the row starting at h.
float logits_lse(uint h) {
  float m = head[h];
  for (uint k = 1u; k < p.K; ++k) m = max(m, head[h + k]);
  float s = 0.0;
  for (uint k = 0u; k < p.K; ++k) s += exp(head[h + k] - m);
  return m + log(s);
}
#endif

uint lane() { return gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * 64u; }

void main() {
  const uint i = lane();
#if defined(ROWS)
  if (i >= p.N) return;
  float m = density[i * p.K];
  for (uint k = 1u; k < p.K; ++k) m = max(m, density[i * p.K + k]);
  float s = 0.0;
  for (uint k = 0u; k < p.K; ++k) s += exp(density[i * p.K + k] - m);
  rows[i] = -(m + log(s));
#elif defined(GRAD)
  const uint W = mdn_width(p.K, p.D);
  if (i >= p.N * W) return;
  const uint n = i / W, w = i % W, h = n * W;
  if (w < p.K) {
    const float pi = exp(head[i] - logits_lse(h));
    const float r = exp(density[n * p.K + w] + rows[n]);
    dhead[i] += p.scale * (pi - r);
    return;
  }
  const bool is_raw = w >= p.K + p.K * p.D;
  const uint kd = is_raw ? w - p.K - p.K * p.D : w - p.K;
  const uint k = kd / p.D, d = kd % p.D;
  const float raw = head[h + mdn_raw_at(p.K, p.D, k, d)];
  const float inv_sigma = exp(-mdn_log_sigma(raw, p.log_sigma_min, p.log_sigma_max));
  const float z = (target[n * p.D + d] - head[h + mdn_mean_at(p.K, p.D, k, d)]) * inv_sigma;
  const float r = exp(density[n * p.K + k] + rows[n]);
  if (!is_raw)
    dhead[i] += -p.scale * r * z * inv_sigma;
  else if (raw >= p.log_sigma_min && raw <= p.log_sigma_max)
    dhead[i] += p.scale * r * (1.0 - z * z);
#else
  if (i >= p.N * p.K) return;
  const uint n = i / p.K, k = i % p.K, h = n * mdn_width(p.K, p.D);
  float a = head[h + k] - logits_lse(h);
  for (uint d = 0u; d < p.D; ++d) {
    const float mu = head[h + mdn_mean_at(p.K, p.D, k, d)];
    const float ls =
        mdn_log_sigma(head[h + mdn_raw_at(p.K, p.D, k, d)], p.log_sigma_min, p.log_sigma_max);
    const float z = (target[n * p.D + d] - mu) * exp(-ls);
    a -= 0.5 * z * z + ls + kHalfLog2Pi;
  }
  density[i] = a;
#endif
}
