#version 450
// LayerNorm gradients (kernels/layernorm.hpp), xhat = (x - mean) * rstd, g = dy * gamma:
//   mode 0, one subgroup per row: dx = rstd * (g - mean(g) - xhat * mean(g * xhat))
//   mode 1, one invocation per column c: dgamma[c] += sum_rows dy * xhat; dbeta[c] += sum dy
// (consecutive lanes take consecutive columns, so each row's loads are contiguous).
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_arithmetic : require

layout(constant_id = 0) const uint SG = 8;
layout(local_size_x_id = 0) in;

layout(std430, binding = 0) readonly buffer DY_ { float dy[]; };
layout(std430, binding = 1) readonly buffer X_ { float x[]; };
layout(std430, binding = 2) readonly buffer Gamma_ { float gamma[]; };
layout(std430, binding = 3) readonly buffer Mean_ { float mean[]; };
layout(std430, binding = 4) readonly buffer Rstd_ { float rstd[]; };
layout(std430, binding = 5) buffer Out0_ { float out0[]; };  // dx (mode 0) or dgamma (mode 1)
layout(std430, binding = 6) buffer Out1_ { float out1[]; };  // dbeta (mode 1)

layout(push_constant) uniform Push { uint rows, D, affine, mode, write0, write1; }
p;

void main() {
  const uint lane = gl_LocalInvocationID.x;
  const uint wg = gl_WorkGroupID.x + gl_WorkGroupID.y * gl_NumWorkGroups.x;
  if (p.mode == 0) {
    const uint row = wg;
    if (row >= p.rows) return;
    const uint base = row * p.D;
    const float mu = mean[row], rs = rstd[row];
    float sg = 0.0, sgx = 0.0;
    for (uint i = lane; i < p.D; i += SG) {
      const float g = p.affine != 0 ? dy[base + i] * gamma[i] : dy[base + i];
      sg += g;
      sgx = fma(g, (x[base + i] - mu) * rs, sgx);
    }
    const float mg = subgroupAdd(sg) / float(p.D), mgx = subgroupAdd(sgx) / float(p.D);
    for (uint i = lane; i < p.D; i += SG) {
      const float g = p.affine != 0 ? dy[base + i] * gamma[i] : dy[base + i];
      const float xh = (x[base + i] - mu) * rs;
      out0[base + i] = rs * (g - mg - xh * mgx);
    }
  } else {
    const uint c = wg * SG + lane;
    if (c >= p.D) return;
    float dg = 0.0, db = 0.0;
    for (uint r = 0; r < p.rows; ++r) {
      const float d = dy[r * p.D + c];
      dg = fma(d, (x[r * p.D + c] - mean[r]) * rstd[r], dg);
      db += d;
    }
    if (p.write0 != 0) out0[c] += dg;
    if (p.write1 != 0) out1[c] += db;
  }
}
