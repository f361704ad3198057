#version 450
// Row normalization shared by layernorm and groupnorm (kernels/layernorm.hpp, groupnorm.hpp):
// one subgroup per row of D floats, two passes (mean, then the variance of x - mean) reduced with
// subgroupAdd; y = (x - mean) * rstd * gamma[c] + beta[c] with c = (row % G) * Cg + i / gdiv.
// LayerNorm: G = 1, gdiv = 1, so c = i. GroupNorm on [B, C, T]: a row is one group's Cg*T
// contiguous floats, G groups, gdiv = T.
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_arithmetic : require

layout(constant_id = 0) const uint SG = 8;
layout(local_size_x_id = 0) in;

layout(std430, binding = 0) readonly buffer X_ { float x[]; };
layout(std430, binding = 1) readonly buffer Gamma_ { float gamma[]; };
layout(std430, binding = 2) readonly buffer Beta_ { float beta[]; };
layout(std430, binding = 3) writeonly buffer Y_ { float y[]; };
layout(std430, binding = 4) writeonly buffer Mean_ { float mean_out[]; };
layout(std430, binding = 5) writeonly buffer Rstd_ { float rstd_out[]; };

layout(push_constant) uniform Push {
  uint rows, D, G, Cg, gdiv;
  float eps;
  uint affine, stats;
}
p;

void main() {
  const uint row = gl_WorkGroupID.x + gl_WorkGroupID.y * gl_NumWorkGroups.x;
  if (row >= p.rows) return;
  const uint lane = gl_LocalInvocationID.x;
  const uint base = row * p.D;
  float s = 0.0;
  for (uint i = lane; i < p.D; i += SG) s += x[base + i];
  const float mean = subgroupAdd(s) / float(p.D);
  float v = 0.0;
  for (uint i = lane; i < p.D; i += SG) {
    const float d = x[base + i] - mean;
    v = fma(d, d, v);
  }
  const float rstd = 1.0 / sqrt(subgroupAdd(v) / float(p.D) + p.eps);
  const uint c0 = (row % p.G) * p.Cg;
  for (uint i = lane; i < p.D; i += SG) {
    float o = (x[base + i] - mean) * rstd;
    if (p.affine != 0) {
      const uint c = c0 + i / p.gdiv;
      o = fma(o, gamma[c], beta[c]);
    }
    y[base + i] = o;
  }
  if (p.stats != 0 && lane == 0) {
    mean_out[row] = mean;
    rstd_out[row] = rstd;
  }
}
