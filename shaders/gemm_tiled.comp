#version 450
// gemm.comp's contract (gemm_epilogue.glsl) in the shape discrete GPUs need: a 16 x 16
// workgroup computes a 64 x 64 tile of C, 4 x 4 outputs per invocation. Each step stages a
// 64 x 16 block of op(A) and a 16 x 64 block of B in shared memory (1024 floats each, 4 per
// invocation, consecutive invocations at consecutive addresses in whatever layout the operand
// has), then every invocation reads its 4 rows and 4 columns from there: 8 memory loads feed
// 256 FMAs per invocation and step, where gemm.comp's lanes load their own B columns.
// Invocation (tx, ty) owns rows ty + 16i and columns tx + 16j: the A reads of a step are one
// broadcast, the B reads and the stores of C consecutive. Edges load zeros and skip stores.
// -DTRANS_A: A stored [K,M]; -DTRANS_B: B stored [N,K].
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require

const uint TS = 16;                      // the workgroup is TS x TS invocations (local_size below)
const uint BM = 64, BN = 64, BK = 16;    // tile of C, and the K depth staged per step
const uint RM = BM / TS, RN = BN / TS;   // outputs per invocation: RM rows x RN columns
const uint LOADS = BM * BK / (TS * TS);  // elements each invocation stages, of A and of B
layout(local_size_x = 16, local_size_y = 16) in;

layout(std430, binding = 0) readonly buffer A_ { float a[]; };
layout(std430, binding = 1) readonly buffer B_ { float b[]; };
layout(std430, binding = 2) readonly buffer Bias_ { float bias[]; };
layout(std430, binding = 3) buffer C_ { float c[]; };
#include "gemm_epilogue.glsl"

// k-major, so a step's reads along m (A) and n (B) are consecutive; the extra column keeps the
// k-fastest stores of the non-transposed A and the transposed B off a single bank.
shared float As[BK][BM + 1];
shared float Bs[BK][BN + 1];

// Element e (< BM*BK) of the A tile at (m0, k0).
void stage_a(uint e, uint m0, uint k0) {
#ifdef TRANS_A
  const uint m = e % BM, k = e / BM;
#else
  const uint m = e / BK, k = e % BK;
#endif
  float v = 0.0;
  if (m0 + m < p.M && k0 + k < p.K) {
#ifdef TRANS_A
    v = a[a_off + (k0 + k) * p.M + m0 + m];
#else
    v = a[a_off + (m0 + m) * p.lda + k0 + k];
#endif
  }
  As[k][m] = v;
}

// Element e (< BK*BN) of the B tile at (k0, n0).
void stage_b(uint e, uint n0, uint k0) {
#ifdef TRANS_B
  const uint n = e / BK, k = e % BK;
#else
  const uint n = e % BN, k = e / BN;
#endif
  float v = 0.0;
  if (n0 + n < p.N && k0 + k < p.K) {
#ifdef TRANS_B
    v = b[b_off + (n0 + n) * p.ldb + k0 + k];
#else
    v = b[b_off + (k0 + k) * p.N + n0 + n];
#endif
  }
  Bs[k][n] = v;
}

void main() {
  batch_offsets();
  const uint tx = gl_LocalInvocationID.x, ty = gl_LocalInvocationID.y;
  const uint tid = gl_LocalInvocationIndex;
  // Row tiles vary fastest, as in gemm.comp: workgroups running together share B's columns.
  const uint m0 = gl_WorkGroupID.x * BM, n0 = gl_WorkGroupID.y * BN;
  float acc[RM][RN];
  [[unroll]] for (uint i = 0; i < RM; ++i) [[unroll]] for (uint j = 0; j < RN; ++j) acc[i][j] = 0.0;

  // Only this loop iterates (lavapipe ends an invocation's loops after 65535 back-edges in all):
  // K / BK steps, at most 1024 for gemm.cpp's K slices.
  for (uint k0 = 0; k0 < p.K; k0 += BK) {
    [[unroll]] for (uint l = 0; l < LOADS; ++l) {
      stage_a(tid + l * TS * TS, m0, k0);
      stage_b(tid + l * TS * TS, n0, k0);
    }
    barrier();
    [[unroll]] for (uint k = 0; k < BK; ++k) {
      float av[RM], bv[RN];
      [[unroll]] for (uint i = 0; i < RM; ++i) av[i] = As[k][ty + TS * i];
      [[unroll]] for (uint j = 0; j < RN; ++j) bv[j] = Bs[k][tx + TS * j];
      [[unroll]] for (uint i = 0; i < RM; ++i) [[unroll]] for (uint j = 0; j < RN; ++j) acc[i][j] =
          fma(av[i], bv[j], acc[i][j]);
    }
    barrier();  // the next step overwrites the tiles
  }

  [[unroll]] for (uint i = 0; i < RM; ++i) {
    const uint m = m0 + ty + TS * i;
    [[unroll]] for (uint j = 0; j < RN; ++j) {
      const uint n = n0 + tx + TS * j;
      if (m < p.M && n < p.N) store(m, n, acc[i][j]);
    }
  }
}
