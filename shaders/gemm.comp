#version 450
// C[M,N] = act(alpha * A·B + bias + beta * C), B stored [K,N] (weights are packed K-major at load).
// A is [M,K], or [K,M] with -DTRANS_A; -DTRANS_B reads B stored [N,K] (both for gradients).
//
// Shaped for how llvmpipe runs compute: a workgroup is one subgroup of SG lanes executed as one
// SIMD vector. Lane l owns columns n0 + l + SG*c (c < TN), so every load of B is SG consecutive
// floats. A is loaded SG consecutive floats at a time and handed to the lanes with subgroup
// shuffles instead of per-lane gathers. Each lane keeps a TM x TN register tile; there is no
// shared memory and no barrier. With few rows (TM = M <= 8) the same kernel is the GEMV path:
// W is streamed once with contiguous loads.
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_shuffle : require
#extension GL_GOOGLE_include_directive : require
#include "activations.glsl"

layout(constant_id = 0) const uint SG = 8;   // lanes = subgroup size
layout(constant_id = 1) const uint TM = 8;   // rows per workgroup
layout(constant_id = 2) const uint TN = 4;   // columns per lane
layout(local_size_x_id = 0) in;

layout(std430, binding = 0) readonly buffer A_ { float a[]; };
layout(std430, binding = 1) readonly buffer B_ { float b[]; };
layout(std430, binding = 2) readonly buffer Bias_ { float bias[]; };
layout(std430, binding = 3) buffer C_ { float c[]; };

layout(push_constant) uniform Push {
  uint M, N, K;
  uint a_off, b_off, bias_off, c_off;
  uint has_bias;
  float alpha, beta;
  uint act;
  uint ldc;  // row stride of C (>= N), so a GEMM can write a column block of a wider matrix
} p;

float load_a(uint m, uint k) {
#ifdef TRANS_A
  return a[p.a_off + k * p.M + m];
#else
  return a[p.a_off + m * p.K + k];
#endif
}

float load_b(uint k, uint n) {
#ifdef TRANS_B
  return b[p.b_off + n * p.K + k];  // B stored [N,K]: a gather, used only by gradients
#else
  return b[p.b_off + k * p.N + n];
#endif
}

void main() {
  const uint lane = gl_LocalInvocationID.x;
  const uint m0 = gl_WorkGroupID.y * TM;
  const uint n0 = gl_WorkGroupID.x * SG * TN;
  float acc[TM][TN];
  for (uint r = 0; r < TM; ++r)
    for (uint j = 0; j < TN; ++j) acc[r][j] = 0.0;

  const bool full = m0 + TM <= p.M && n0 + SG * TN <= p.N;
  for (uint k0 = 0; k0 < p.K; k0 += SG) {
    const uint kn = min(SG, p.K - k0);
    // One vector of A per row (or per k with TRANS_A): lane l holds element l of it.
    float av[TM > SG ? TM : SG];
#ifdef TRANS_A
    // av[j] holds A(m0 + lane, k0 + j): rows are handed out by shuffling lane r.
    for (uint j = 0; j < SG; ++j)
      av[j] = (j < kn && m0 + lane < p.M) ? load_a(m0 + lane, k0 + j) : 0.0;
#else
    // av[r] holds A(m0 + r, k0 + lane): k values are handed out by shuffling lane j.
    for (uint r = 0; r < TM; ++r)
      av[r] = (lane < kn && (full || m0 + r < p.M)) ? load_a(m0 + r, k0 + lane) : 0.0;
#endif
    for (uint j = 0; j < SG; ++j) {
      if (j >= kn) break;
      const uint k = k0 + j;
      float bv[TN];
      for (uint t = 0; t < TN; ++t) {
        const uint n = n0 + lane + SG * t;
        bv[t] = (full || n < p.N) ? load_b(k, n) : 0.0;
      }
      for (uint r = 0; r < TM; ++r) {
#ifdef TRANS_A
        const float ar = subgroupShuffle(av[j], r);
#else
        const float ar = subgroupShuffle(av[r], j);
#endif
        for (uint t = 0; t < TN; ++t) acc[r][t] = fma(ar, bv[t], acc[r][t]);
      }
    }
  }

  for (uint r = 0; r < TM; ++r) {
    const uint m = m0 + r;
    if (m >= p.M) break;
    for (uint t = 0; t < TN; ++t) {
      const uint n = n0 + lane + SG * t;
      if (n >= p.N) continue;
      float v = p.alpha * acc[r][t];
      if (p.has_bias != 0) v += bias[p.bias_off + n];
      const uint at = p.c_off + m * p.ldc + n;
      if (p.beta != 0.0) v += p.beta * c[at];
      c[at] = activate(v, p.act);
    }
  }
}
