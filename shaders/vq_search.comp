#version 450
// VQ nearest-code search, fused: for TM rows of x [N, D] per workgroup, the squared L2 distance
// to every code up to the per-row constant ‖x‖², d(n) = ‖c_n‖² − 2 x·c_n, the argmin (ties to
// the lowest index), then the index (as a float, exact below 2^24) and the chosen code's row.
//
// The x·cᵀ part is gemm.comp's tiling: the codebook is packed [D, K] so lane l owns codes
// n0 + l + SG*t and every load of it is SG consecutive floats; x is loaded SG floats at a time
// and handed out with shuffles. Each lane visits its codes in increasing order and keeps the
// first minimum (strict <); the subgroup then takes the minimum value and, among lanes holding
// it, the lowest index.
//
// lavapipe stops every loop of an invocation once their back-edges add up to 65535 (gallivm's
// LP_MAX_TGSI_LOOP_ITERATIONS, shared by all loops), silently. Inner loops over SG, TM, TN are
// therefore unrolled (no break), leaving ceil(K / (SG*TN)) * (ceil(D / SG) + 1) iterations and
// TM * (ceil(D / SG) + 1) for the quantized rows: 34k at K = 8192, D = 1024, SG = 8 (fewer at
// more lanes); kernels/vq.cpp checks the bound on CPU devices.
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_arithmetic : require
#extension GL_KHR_shader_subgroup_shuffle : require
#extension GL_EXT_control_flow_attributes : require

layout(constant_id = 0) const uint SG = 8;  // lanes = subgroup size
layout(constant_id = 1) const uint TM = 8;  // rows per workgroup
layout(constant_id = 2) const uint TN = 4;  // codes per lane per tile
layout(local_size_x_id = 0) in;

layout(std430, binding = 0) readonly buffer X_ { float x[]; };        // [N, D]
layout(std430, binding = 1) readonly buffer Ct_ { float ct[]; };      // [D, K]
layout(std430, binding = 2) readonly buffer Norm_ { float norm[]; };  // [K], ‖c‖²
layout(std430, binding = 3) readonly buffer C_ { float cb[]; };       // [K, D]
layout(std430, binding = 4) writeonly buffer Idx_ { float idx[]; };   // [N]
layout(std430, binding = 5) writeonly buffer Qz_ { float qz[]; };     // [N, D]

layout(push_constant) uniform Push {
  uint N, K, D;
  uint write_q;  // 0: indices only (qz unbound)
}
p;

void main() {
  // The subgroup's own numbering, which subgroupShuffle addresses: Vulkan does not promise it
  // equals the local invocation ID, even when the workgroup is one full subgroup.
  const uint lane = gl_SubgroupInvocationID;
  const uint m0 = (gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x) * TM;
  if (m0 >= p.N) return;  // whole workgroup past the end (2-D grid)
  const bool full_m = m0 + TM <= p.N;
  float best[TM];
  uint bidx[TM];
  for (uint r = 0; r < TM; ++r) {
    best[r] = uintBitsToFloat(0x7f800000u);  // +inf
    bidx[r] = 0xffffffffu;
  }

  for (uint n0 = 0; n0 < p.K; n0 += SG * TN) {
    const bool full = full_m && n0 + SG * TN <= p.K;
    float acc[TM][TN];
    for (uint r = 0; r < TM; ++r)
      for (uint t = 0; t < TN; ++t) acc[r][t] = 0.0;
    for (uint k0 = 0; k0 < p.D; k0 += SG) {
      const uint kn = min(SG, p.D - k0);
      float av[TM];
      for (uint r = 0; r < TM; ++r)
        av[r] = (lane < kn && (full_m || m0 + r < p.N)) ? x[(m0 + r) * p.D + k0 + lane] : 0.0;
      [[unroll]] for (uint j = 0; j < SG; ++j) {  // no break: unrolled (see top)
        const bool kin = j < kn;
        float bv[TN];
        for (uint t = 0; t < TN; ++t) {
          const uint n = n0 + lane + SG * t;
          bv[t] = (kin && (full || n < p.K)) ? ct[(k0 + j) * p.K + n] : 0.0;
        }
        for (uint r = 0; r < TM; ++r) {
          const float ar = subgroupShuffle(av[r], j);
          for (uint t = 0; t < TN; ++t) acc[r][t] = fma(ar, bv[t], acc[r][t]);
        }
      }
    }
    for (uint t = 0; t < TN; ++t) {
      const uint n = n0 + lane + SG * t;
      const bool nin = full || n < p.K;
      const float cn = nin ? norm[n] : 0.0;
      for (uint r = 0; r < TM; ++r) {
        const float d = fma(-2.0, acc[r][t], cn);
        if (nin && d < best[r]) {
          best[r] = d;
          bidx[r] = n;
        }
      }
    }
  }

  for (uint r = 0; r < TM; ++r) {
    const uint m = m0 + r;
    const float mn = subgroupMin(best[r]);
    uint id = subgroupMin(best[r] == mn ? bidx[r] : 0xffffffffu);
    if (id >= p.K) id = 0;  // all distances NaN
    if (m >= p.N) break;
    if (lane == 0) idx[m] = float(id);
    if (p.write_q != 0)
      for (uint d0 = 0; d0 < p.D; d0 += SG) {  // uniform trip count
        const uint d = d0 + lane;
        if (d < p.D) qz[m * p.D + d] = cb[id * p.D + d];
      }
  }
}
