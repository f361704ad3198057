#version 450
// C[M,N] = act(alpha * A·B + bias + beta * C), B stored [K,N] (weights are packed K-major at load).
// A is [M,K], or [K,M] with -DTRANS_A; -DTRANS_B reads B stored [N,K] (a gather: gradients only;
// few-row products with such a B take gemv.comp instead).
//
// Shaped for how llvmpipe runs compute: a workgroup is one subgroup of SG lanes executed as one
// SIMD vector. Lane l owns the column group l + SG*t (t < TN) of the workgroup's tile, so each
// load of B is SG consecutive elements; A values are the same for every lane (uniform scalar
// loads). Each lane keeps a TM x TN register tile; no shared memory, no barrier.
// -DVEC4: column groups are vec4s (needs N and the B offset divisible by 4): 4x fewer loads.
// -DTEXELS (with VEC4): B read through a texel buffer, which llvmpipe fetches with gathers where
// a storage load at lane-varying addresses is a loop over the lanes (docs/RUNTIME.md).
// TM x TN are constants 1 and 2: chosen per device for the forward products (kernels/variants.hpp),
// 16 x 8 floats or 16 x 4 vec4s for the gradients' layouts.
#extension GL_GOOGLE_include_directive : require

#ifdef VEC4
#define TN_DEFAULT 4u
#define VEC vec4
#define W 4u
#else
#define TN_DEFAULT 8u
#define VEC float
#define W 1u
#endif
layout(constant_id = 0) const uint SG = 8;           // lanes: the device's subgroup size
layout(constant_id = 1) const uint TM = 16u;         // rows per workgroup
layout(constant_id = 2) const uint TN = TN_DEFAULT;  // column groups per lane
layout(local_size_x_id = 0) in;

layout(std430, binding = 0) readonly buffer A_ { float a[]; };
#ifdef TEXELS
layout(binding = 1) uniform usamplerBuffer b_texels;  // B as 16-byte texels (VEC4 only)
#else
layout(std430, binding = 1) readonly buffer B_ { VEC b[]; };
#endif
layout(std430, binding = 2) readonly buffer Bias_ { float bias[]; };
layout(std430, binding = 3) buffer C_ { float c[]; };
#include "gemm_epilogue.glsl"

float load_a(uint m, uint k) {
#ifdef TRANS_A
  return a[a_off + k * p.M + m];
#else
  return a[a_off + m * p.lda + k];
#endif
}

// Column group g (columns g*W .. g*W + W-1) of row k of B.
VEC load_b(uint k, uint g) {
#if defined(TEXELS)
  return uintBitsToFloat(texelFetch(b_texels, int(b_off / W + k * (p.N / W) + g)));
#elif defined(TRANS_B)
  return b[b_off + g * p.ldb + k];
#else
  return b[b_off / W + k * (p.N / W) + g];
#endif
}

VEC acc[TM][TN];

// One k step of the tile. `guarded` is a constant at each call site, so interior tiles run
// without bounds checks.
void step(uint m0, uint g0, uint lane, uint k, bool guarded) {
  VEC bv[TN];
  for (uint t = 0; t < TN; ++t) {
    const uint g = g0 + lane + SG * t;
    bv[t] = (!guarded || g * W < p.N) ? load_b(k, g) : VEC(0.0);
  }
  for (uint r = 0; r < TM; ++r) {
    const float ar = (!guarded || m0 + r < p.M) ? load_a(m0 + r, k) : 0.0;
    for (uint t = 0; t < TN; ++t) acc[r][t] = fma(VEC(ar), bv[t], acc[r][t]);
  }
}

void main() {
  batch_offsets();
  const uint lane = gl_LocalInvocationID.x;
  // Row tiles vary fastest, so workgroups that run together share one column strip of B in
  // cache (A is the smaller operand in every product here).
  const uint m0 = gl_WorkGroupID.x * TM;
  const uint g0 = gl_WorkGroupID.y * SG * TN;  // first column group of the tile
  for (uint r = 0; r < TM; ++r)
    for (uint t = 0; t < TN; ++t) acc[r][t] = VEC(0.0);

  if (m0 + TM <= p.M && (g0 + SG * TN) * W <= p.N) {
    for (uint k = 0; k < p.K; ++k) step(m0, g0, lane, k, false);
  } else {
    for (uint k = 0; k < p.K; ++k) step(m0, g0, lane, k, true);
  }

  for (uint r = 0; r < TM; ++r) {
    const uint m = m0 + r;
    if (m >= p.M) break;
    for (uint t = 0; t < TN; ++t) {
      const uint g = g0 + lane + SG * t;
      if (g * W >= p.N) continue;
#ifdef VEC4
      for (uint e = 0; e < 4; ++e) store(m, g * 4 + e, acc[r][t][e]);
#else
      store(m, g, acc[r][t]);
#endif
    }
  }
}
