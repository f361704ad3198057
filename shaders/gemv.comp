#version 450
// GEMV path for few rows: Y[m,n] = act(alpha * sum_k X[m,k] W[n,k] + bias[n] + beta Y[m,n]),
// m < TM <= 8, W in PyTorch layout [N,K]. The subgroup's lanes split K: each streams vec4s of
// one W row (SG*4 consecutive floats per step, sequential in memory), and the partial sums are
// reduced with subgroupAdd. Needs K, and the X and W offsets, divisible by 4 (gemm.cpp checks).
// The grid's z runs a batch of such products (gemm_epilogue.glsl's strides).
// -DTEXELS reads W through a texel buffer instead (vk::kTexelFormat): llvmpipe fetches texels
// with gathers, where a storage load at a lane-varying address is a loop over the lanes, 3x
// slower without AVX-512 (docs/BENCHMARKS.md "Why the GEMV collapsed on AVX2").
#extension GL_GOOGLE_include_directive : require
#extension GL_KHR_shader_subgroup_arithmetic : require
#include "activations.glsl"

#ifndef TM
#define TM 1u  // rows of X (the batch)
#endif
layout(constant_id = 0) const uint SG = 8;
layout(constant_id = 1) const uint ROWS = 4u;  // outputs n per workgroup (a tuned choice)
layout(local_size_x_id = 0) in;

layout(std430, binding = 0) readonly buffer X_ { vec4 x4[]; };
#ifdef TEXELS
layout(binding = 1) uniform usamplerBuffer w_texels;  // W as 16-byte texels (vk::kTexelFormat)
#define LOAD_W(i) uintBitsToFloat(texelFetch(w_texels, int(i)))
#else
layout(std430, binding = 1) readonly buffer W_ { vec4 w4[]; };
#define LOAD_W(i) w4[i]
#endif
layout(std430, binding = 2) readonly buffer Bias_ { float bias[]; };
layout(std430, binding = 3) buffer Y_ { float y[]; };

layout(push_constant) uniform Push {
  uint M, N, K;
  uint a_off, b_off, bias_off, c_off;
  uint has_bias;
  float alpha, beta;
  uint act;
  uint ldc;
  uint lda, ldb;                   // unused: gemm.cpp hands this kernel whole rows
  uint a_batch, b_batch, c_batch;  // element strides between a batch's products (the grid's z)
}
p;

void main() {
  const uint lane = gl_LocalInvocationID.x;
  const uint n0 = gl_WorkGroupID.x * ROWS, z = gl_WorkGroupID.z;
  const uint a_off = p.a_off + z * p.a_batch, b_off = p.b_off + z * p.b_batch;
  const uint c_off = p.c_off + z * p.c_batch;
  const uint k4 = p.K / 4;
  vec4 acc[TM][ROWS];
  for (uint m = 0; m < TM; ++m)
    for (uint r = 0; r < ROWS; ++r) acc[m][r] = vec4(0.0);
  const uint rows = min(ROWS, p.N - n0);
  for (uint q = lane; q < k4; q += SG) {
    vec4 xv[TM];
    for (uint m = 0; m < TM; ++m) xv[m] = m < p.M ? x4[a_off / 4 + m * k4 + q] : vec4(0.0);
    for (uint r = 0; r < ROWS; ++r) {
      const vec4 wv = r < rows ? LOAD_W(b_off / 4 + (n0 + r) * k4 + q) : vec4(0.0);
      for (uint m = 0; m < TM; ++m) acc[m][r] = fma(xv[m], wv, acc[m][r]);
    }
  }
  for (uint m = 0; m < TM; ++m) {
    for (uint r = 0; r < ROWS; ++r) {
      const vec4 v4 = acc[m][r];
      const float s = subgroupAdd(v4.x + v4.y + v4.z + v4.w);
      if (lane == 0 && m < p.M && r < rows) {
        const uint n = n0 + r;
        float v = p.alpha * s;
        if (p.has_bias != 0) v += bias[p.bias_off + n];
        const uint at = c_off + m * p.ldc + n;
        if (p.beta != 0.0) v += p.beta * y[at];
        y[at] = activate(v, p.act);
      }
    }
  }
}
