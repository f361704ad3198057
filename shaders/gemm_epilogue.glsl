// The push constants and the epilogue shared by the GEMM variants (gemm.comp, gemm_tiled.comp),
// which compute one contract: C[M,N] = act(alpha * op(A)·B + bias + beta * C) (kernels/gemm.cpp
// fills GemmPush). Include after declaring bias[] and c[].
#ifndef CASG_GEMM_EPILOGUE_GLSL
#define CASG_GEMM_EPILOGUE_GLSL
#include "activations.glsl"

layout(push_constant) uniform Push {
  uint M, N, K;
  uint a_off, b_off, bias_off, c_off;
  uint has_bias;
  float alpha, beta;
  uint act;
  uint ldc;  // row stride of C (>= N), so a GEMM can write a column block of a wider matrix
  uint lda;  // row stride of A (not TRANS_A) and of B (TRANS_B): K, or more for a K slice
  uint ldb;
} p;

// C[m,n] from the product's value there.
void store(uint m, uint n, float value) {
  float v = p.alpha * value;
  if (p.has_bias != 0) v += bias[p.bias_off + n];
  const uint at = p.c_off + m * p.ldc + n;
  if (p.beta != 0.0) v += p.beta * c[at];
  c[at] = activate(v, p.act);
}

#endif
