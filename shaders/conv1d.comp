#version 450
// conv1d forward (kernels/conv1d.hpp): y[b, co, t] = act(bias[co] + sum_{ci, k} w[co, ci, k] *
// xpad[b, g*Cin_g + ci, t*stride + k*dil - pad_left]), g = co's group.
//
// A GEMM over r = ci*K + k with the im2col matrix never stored, shaped like gemm.comp: one
// subgroup per workgroup, lane l owns output steps t0 + l + SG*j (j < TN) so x loads are SG
// consecutive floats at stride 1; the TM weight rows are loaded SG r-values at a time (rows of w
// are contiguous) and handed out by subgroup shuffles. A workgroup's TM channels never straddle a
// group. Padding is resolved in the load: tiles whose windows are all inside x skip the checks.
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_shuffle : require
#extension GL_GOOGLE_include_directive : require
#include "activations.glsl"

layout(constant_id = 0) const uint SG = 8;  // lanes = subgroup size
layout(constant_id = 1) const uint TM = 8;  // output channels per workgroup
layout(constant_id = 2) const uint TN = 4;  // output steps per lane
layout(local_size_x_id = 0) in;

layout(std430, binding = 0) readonly buffer X_ { float x[]; };
layout(std430, binding = 1) readonly buffer W_ { float w[]; };
layout(std430, binding = 2) readonly buffer Bias_ { float bias[]; };
layout(std430, binding = 3) writeonly buffer Y_ { float y[]; };

layout(push_constant) uniform Push {
  uint Cin, T, Cout, K, Tout;
  uint stride, dilation, pad_left;
  uint cin_g, cout_g;
  uint replicate, has_bias, act;
  uint co_blocks;
  uint mode, n, batch;
}
p;

void main() {
  // The subgroup's own numbering, which subgroupShuffle addresses: Vulkan does not promise it
  // equals the local invocation ID, even when the workgroup is one full subgroup.
  const uint lane = gl_SubgroupInvocationID;
  const uint t0 = gl_WorkGroupID.x * SG * TN;
  const uint grp = gl_WorkGroupID.y / p.co_blocks;
  const uint co0 = grp * p.cout_g + (gl_WorkGroupID.y % p.co_blocks) * TM;
  const uint co_end = (grp + 1) * p.cout_g;
  const uint b = gl_WorkGroupID.z;
  const uint R = p.cin_g * p.K;
  const uint x_base = (b * p.Cin + grp * p.cin_g) * p.T;

  // Window start of each of this lane's output steps, relative to x's first element.
  int pos[TN];
  for (uint j = 0; j < TN; ++j) pos[j] = int((t0 + lane + SG * j) * p.stride) - int(p.pad_left);
  // Every window of the tile (including steps past Tout) inside [0, T): no checks needed.
  const int first = int(t0 * p.stride) - int(p.pad_left);
  const int last = int((t0 + SG * TN - 1) * p.stride + (p.K - 1) * p.dilation) - int(p.pad_left);
  const bool inside = first >= 0 && last < int(p.T);

  float acc[TM][TN];
  for (uint r = 0; r < TM; ++r)
    for (uint j = 0; j < TN; ++j) acc[r][j] = 0.0;

  for (uint r0 = 0; r0 < R; r0 += SG) {
    const uint kn = min(SG, R - r0);
    float av[TM];
    for (uint r = 0; r < TM; ++r)
      av[r] = (lane < kn && co0 + r < co_end) ? w[(co0 + r) * R + r0 + lane] : 0.0;
    uint ci = r0 / p.K, k = r0 % p.K;
    for (uint jj = 0; jj < SG; ++jj) {
      if (jj >= kn) break;
      const uint row = x_base + ci * p.T;
      const int off = int(k * p.dilation);
      float xv[TN];
      if (inside) {
        for (uint j = 0; j < TN; ++j) xv[j] = x[row + uint(pos[j] + off)];
      } else {
        for (uint j = 0; j < TN; ++j) {
          int s = pos[j] + off;
          if (p.replicate != 0) {
            xv[j] = x[row + uint(clamp(s, 0, int(p.T) - 1))];
          } else {
            xv[j] = (s >= 0 && s < int(p.T)) ? x[row + uint(s)] : 0.0;
          }
        }
      }
      for (uint r = 0; r < TM; ++r) {
        const float a = subgroupShuffle(av[r], jj);
        for (uint j = 0; j < TN; ++j) acc[r][j] = fma(a, xv[j], acc[r][j]);
      }
      if (++k == p.K) {
        k = 0;
        ++ci;
      }
    }
  }

  for (uint r = 0; r < TM; ++r) {
    const uint co = co0 + r;
    if (co >= co_end) break;
    const float bv = p.has_bias != 0 ? bias[co] : 0.0;
    for (uint j = 0; j < TN; ++j) {
      const uint t = t0 + lane + SG * j;
      if (t < p.Tout) y[(b * p.Cout + co) * p.Tout + t] = activate(acc[r][j] + bv, p.act);
    }
  }
}
