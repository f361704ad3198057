// The push constants and the epilogue shared by the GEMM variants (gemm.comp, gemm_tiled.comp),
// which compute one contract: C[M,N] = act(alpha * op(A)·B + bias + beta * C) (kernels/gemm.cpp
// fills GemmPush), for each product of a batch. Include after declaring bias[] and c[]; main()
// calls batch_offsets() first.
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
  uint a_batch, b_batch, c_batch;  // element strides between a batch's products (the grid's z)
}
p;

// Where this workgroup's product of the batch starts in A, B and C (set by batch_offsets()).
uint a_off, b_off, c_off;
void batch_offsets() {
  const uint z = gl_WorkGroupID.z;
  a_off = p.a_off + z * p.a_batch;
  b_off = p.b_off + z * p.b_batch;
  c_off = p.c_off + z * p.c_batch;
}

// C[m,n] from the product's value there.
void store(uint m, uint n, float value) {
  float v = p.alpha * value;
  if (p.has_bias != 0) v += bias[p.bias_off + n];
  const uint at = c_off + m * p.ldc + n;
  if (p.beta != 0.0) v += p.beta * c[at];
  c[at] = activate(v, p.act);
}

#endif
