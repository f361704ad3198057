#version 450
// mdn_nll (kernels/mdn.hpp) in three passes, one variant each:
//   mdn_nll:       one subgroup per (row n, component k), its lanes over the dims:
//                  density[n, k] = log π_k + Σ_d log N(x_d; μ_kd, σ_kd), log π from the logits'
//                  log-sum-exp taken from their maximum.
//   mdn_nll_rows:  (-DROWS) one lane per row: rows[n] = −logsumexp_k density[n, k] = −log p.
//   mdn_nll_grad:  (-DGRAD) one subgroup per (row, component), its lanes over the dims, lane 0
//                  also the logit's: dhead += p.scale · d(−log p_n)/d head, with
//                  r_k = exp(density[n, k] + rows[n]) the posterior of component k.
// A workgroup is one subgroup (SG lanes, the device's), so a sum over the dims needs no
// barrier. The CPU reference computes the same in double.
#extension GL_GOOGLE_include_directive : require
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_arithmetic : require
#include "mdn.glsl"

layout(constant_id = 0) const uint SG = 8;
layout(local_size_x_id = 0) in;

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

void main() {
  const uint group = gl_WorkGroupID.x + gl_WorkGroupID.y * gl_NumWorkGroups.x;
  const uint lane = gl_LocalInvocationID.x;
#if defined(ROWS)
  const uint n = group * SG + lane;
  if (n >= p.N) return;
  float m = density[n * p.K];
  for (uint k = 1u; k < p.K; ++k) m = max(m, density[n * p.K + k]);
  float s = 0.0;
  for (uint k = 0u; k < p.K; ++k) s += exp(density[n * p.K + k] - m);
  rows[n] = -(m + log(s));
#else
  const uint nk = group;  // the (row, component) pair
  if (nk >= p.N * p.K) return;
  const uint n = nk / p.K, k = nk % p.K, h = n * mdn_width(p.K, p.D);
#if defined(GRAD)
  const float r = exp(density[nk] + rows[n]);
  if (lane == 0u) dhead[h + k] += p.scale * (exp(head[h + k] - logits_lse(h)) - r);
  for (uint d = lane; d < p.D; d += SG) {
    const uint im = h + mdn_mean_at(p.K, p.D, k, d), is = h + mdn_raw_at(p.K, p.D, k, d);
    const float raw = head[is];
    const float inv_sigma = exp(-mdn_log_sigma(raw, p.log_sigma_min, p.log_sigma_max));
    const float z = (target[n * p.D + d] - head[im]) * inv_sigma;
    dhead[im] += -p.scale * r * z * inv_sigma;
    if (raw >= p.log_sigma_min && raw <= p.log_sigma_max) dhead[is] += p.scale * r * (1.0 - z * z);
  }
#else
  float part = 0.0;
  for (uint d = lane; d < p.D; d += SG) {
    const float mu = head[h + mdn_mean_at(p.K, p.D, k, d)];
    const float ls =
        mdn_log_sigma(head[h + mdn_raw_at(p.K, p.D, k, d)], p.log_sigma_min, p.log_sigma_max);
    const float z = (target[n * p.D + d] - mu) * exp(-ls);
    part -= 0.5 * z * z + ls + kHalfLog2Pi;
  }
  const float sum = subgroupAdd(part);
  if (lane == 0u) density[nk] = head[h + k] - logits_lse(h) + sum;
#endif
#endif
}
