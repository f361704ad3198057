#version 450
// gemv.comp on packed weights (kernels/weight_format.hpp): Y[m,n] = act(alpha * sum_k X[m,k]
// W[n,k] + bias[n] + beta Y[m,n]) for a block of TM <= 8 rows of X (the grid's x: more rows are
// more blocks, which run back to back on one strip of W while it is in cache), ROWS outputs n a
// workgroup (the grid's y), W [N,K] in F16 (8 halves per uvec4) or Q8 (16
// int8 per uvec4, one fp32 scale per 32 weights of a row). Each lane streams uvec4s of a row and
// dequantises them in registers: on llvmpipe a kernel's speed is its load count, and a uvec4
// carries 2x (f16) or 4x (q8) the weights a vec4 does. Activations and sums stay fp32.
// W's rows are padded with zeros to whole blocks of 32; X is read up to K. Needs K and the X offset
// multiples of 4 (gemv_packed.cpp checks).
#extension GL_GOOGLE_include_directive : require
#extension GL_KHR_shader_subgroup_arithmetic : require
#include "activations.glsl"

#ifndef TM
#define TM 1u  // rows of X a workgroup (the batch, or a block of it)
#endif
#if defined(Q8)
#define PER_LOAD 16u  // weights per uvec4
#else
#define F16
#define PER_LOAD 8u
#endif
#define X4_PER_LOAD (PER_LOAD / 4u)
layout(constant_id = 0) const uint SG = 8;
layout(constant_id = 1) const uint ROWS = 4u;  // outputs n per workgroup (a tuned choice)
layout(local_size_x_id = 0) in;

layout(std430, binding = 0) readonly buffer X_ { vec4 x4[]; };
#ifdef TEXELS  // as in gemv.comp
layout(binding = 1) uniform usamplerBuffer w_texels;
#define LOAD_W(i) texelFetch(w_texels, int(i))
#else
layout(std430, binding = 1) readonly buffer W_ { uvec4 w[]; };
#define LOAD_W(i) w[i]
#endif
layout(std430, binding = 2) readonly buffer Scales_ { float scale[]; };  // Q8: [N, K/32]
layout(std430, binding = 3) readonly buffer Bias_ { float bias[]; };
layout(std430, binding = 4) buffer Y_ { float y[]; };

layout(push_constant) uniform Push {
  uint M, N, K;
  uint a_off, c_off, ldc;
  uint has_bias;
  float alpha, beta;
  uint act;
}
p;

// Weights 4j .. 4j+3 of the 16-byte load u (times the block's scale d for Q8), as the CPU's
// dequantize_row computes them.
vec4 dequantize(uvec4 u, uint j, float d) {
#if defined(F16)
  return vec4(unpackHalf2x16(u[2u * j]), unpackHalf2x16(u[2u * j + 1u]));
#else
  const int word = int(u[j]);
  return vec4(float(bitfieldExtract(word, 0, 8)), float(bitfieldExtract(word, 8, 8)),
              float(bitfieldExtract(word, 16, 8)), float(bitfieldExtract(word, 24, 8))) *
         d;
#endif
}

void main() {
  const uint lane = gl_LocalInvocationID.x;
  const uint m0 = gl_WorkGroupID.x * TM, n0 = gl_WorkGroupID.y * ROWS;
  const uint mn = min(TM, p.M - m0);  // this block's rows
  const uint blocks = (p.K + 31u) / 32u, loads = blocks * 32u / PER_LOAD, k4 = p.K / 4u;
  vec4 acc[TM][ROWS];
  for (uint m = 0; m < TM; ++m)
    for (uint r = 0; r < ROWS; ++r) acc[m][r] = vec4(0.0);
  const uint rows = min(ROWS, p.N - n0);
  for (uint q = lane; q < loads; q += SG) {
    uvec4 u[ROWS];
    float d[ROWS];
    for (uint r = 0; r < ROWS; ++r) {
      u[r] = r < rows ? LOAD_W((n0 + r) * loads + q) : uvec4(0);
#if defined(Q8)
      d[r] = r < rows ? scale[(n0 + r) * blocks + q * PER_LOAD / 32u] : 0.0;
#else
      d[r] = 1.0;
#endif
    }
    for (uint j = 0; j < X4_PER_LOAD; ++j) {
      vec4 xv[TM];
      const uint at = q * X4_PER_LOAD + j;  // past K: the row's zero padding
      for (uint m = 0; m < TM; ++m)
        xv[m] = m < mn && at < k4 ? x4[p.a_off / 4u + (m0 + m) * k4 + at] : vec4(0.0);
      for (uint r = 0; r < ROWS; ++r) {
        const vec4 wv = dequantize(u[r], j, d[r]);
        for (uint m = 0; m < TM; ++m) acc[m][r] = fma(xv[m], wv, acc[m][r]);
      }
    }
  }
  for (uint m = 0; m < TM; ++m) {
    for (uint r = 0; r < ROWS; ++r) {
      const vec4 v4 = acc[m][r];
      const float s = subgroupAdd(v4.x + v4.y + v4.z + v4.w);
      if (lane == 0 && m < mn && r < rows) {
        const uint n = n0 + r;
        float v = p.alpha * s;
        if (p.has_bias != 0) v += bias[n];
        const uint at = p.c_off + (m0 + m) * p.ldc + n;
        if (p.beta != 0.0) v += p.beta * y[at];
        y[at] = activate(v, p.act);
      }
    }
  }
}
