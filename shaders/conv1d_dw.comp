#version 450
// conv1d weight gradient (kernels/conv1d.hpp): dw[co, r] += sum_{b, t} dy[b, co, t] *
// xpad[b, g*Cin_g + r / K, t*stride + (r % K)*dil - pad_left], a GEMM over (b, t) with the im2col
// matrix never stored. Shaped like conv1d.comp with the roles swapped: lane l owns weight
// columns r0 + l + SG*j (j < TN), consecutive k, so x loads are consecutive at dilation 1; dy
// is loaded SG steps at a time per channel row and handed out by subgroup shuffles.
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_shuffle : require

layout(constant_id = 0) const uint SG = 8;
layout(constant_id = 1) const uint TM = 8;  // output channels per workgroup
layout(constant_id = 2) const uint TN = 4;  // weight columns per lane
layout(local_size_x_id = 0) in;

layout(std430, binding = 0) readonly buffer X_ { float x[]; };
layout(std430, binding = 1) readonly buffer DY_ { float dy[]; };
layout(std430, binding = 2) buffer DW_ { float dw[]; };

layout(push_constant) uniform Push {
  uint Cin, T, Cout, K, Tout;
  uint stride, dilation, pad_left;
  uint cin_g, cout_g;
  uint replicate, has_bias, act;
  uint co_blocks;
  uint mode, n, batch, tq;
}
p;

void main() {
  // The subgroup's own numbering, which subgroupShuffle addresses: Vulkan does not promise it
  // equals the local invocation ID, even when the workgroup is one full subgroup.
  const uint lane = gl_SubgroupInvocationID;
  const uint r0 = gl_WorkGroupID.x * SG * TN;
  const uint grp = gl_WorkGroupID.y / p.co_blocks;
  const uint co0 = grp * p.cout_g + (gl_WorkGroupID.y % p.co_blocks) * TM;
  const uint co_end = (grp + 1) * p.cout_g;
  const uint R = p.cin_g * p.K;

  uint row[TN];  // x row of column r within batch 0
  int off[TN];   // window offset of column r
  bool valid[TN];
  for (uint j = 0; j < TN; ++j) {
    const uint r = r0 + lane + SG * j;
    valid[j] = r < R;
    const uint rr = valid[j] ? r : 0;
    row[j] = (grp * p.cin_g + rr / p.K) * p.T;
    off[j] = int((rr % p.K) * p.dilation) - int(p.pad_left);
  }
  const int min_off = -int(p.pad_left);
  const int max_off = int((p.K - 1) * p.dilation) - int(p.pad_left);

  float acc[TM][TN];
  for (uint m = 0; m < TM; ++m)
    for (uint j = 0; j < TN; ++j) acc[m][j] = 0.0;

  for (uint b = 0; b < p.batch; ++b) {
    const uint xb = b * p.Cin * p.T;
    for (uint t0 = 0; t0 < p.Tout; t0 += SG) {
      const uint kn = min(SG, p.Tout - t0);
      float av[TM];
      for (uint m = 0; m < TM; ++m)
        av[m] =
            (lane < kn && co0 + m < co_end) ? dy[(b * p.Cout + co0 + m) * p.Tout + t0 + lane] : 0.0;
      const bool inside =
          int(t0 * p.stride) + min_off >= 0 && int((t0 + SG - 1) * p.stride) + max_off < int(p.T);
      for (uint jj = 0; jj < SG; ++jj) {
        if (jj >= kn) break;
        const int pos = int((t0 + jj) * p.stride);
        float xv[TN];
        for (uint j = 0; j < TN; ++j) {
          const int s = pos + off[j];
          if (inside) {
            xv[j] = x[xb + row[j] + uint(s)];
          } else if (p.replicate != 0) {
            xv[j] = x[xb + row[j] + uint(clamp(s, 0, int(p.T) - 1))];
          } else {
            xv[j] = (s >= 0 && s < int(p.T)) ? x[xb + row[j] + uint(s)] : 0.0;
          }
        }
        for (uint m = 0; m < TM; ++m) {
          const float a = subgroupShuffle(av[m], jj);
          for (uint j = 0; j < TN; ++j) acc[m][j] = fma(a, xv[j], acc[m][j]);
        }
      }
    }
  }

  for (uint m = 0; m < TM; ++m) {
    const uint co = co0 + m;
    if (co >= co_end) break;
    for (uint j = 0; j < TN; ++j)
      if (valid[j]) dw[co * R + r0 + lane + SG * j] += acc[m][j];
  }
}
