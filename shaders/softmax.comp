#version 450
// Softmax over the last dim (kernels/softmax.hpp), one subgroup per row of D floats:
//   mode 0: y = exp(x - max) / sum exp(x - max)              (a = x)
//   mode 1: dx = y * (dy - sum(dy * y))                      (a = y, b = dy)
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_arithmetic : require

layout(constant_id = 0) const uint SG = 8;
layout(local_size_x_id = 0) in;

layout(std430, binding = 0) readonly buffer A_ { float a[]; };
layout(std430, binding = 1) readonly buffer B_ { float b[]; };
layout(std430, binding = 2) writeonly buffer Out_ { float o[]; };

layout(push_constant) uniform Push { uint rows, D, mode; }
p;

void main() {
  const uint row = gl_WorkGroupID.x + gl_WorkGroupID.y * gl_NumWorkGroups.x;
  if (row >= p.rows) return;
  const uint lane = gl_LocalInvocationID.x;
  const uint base = row * p.D;
  if (p.mode == 0) {
    float m = -3.402823466e38;
    for (uint i = lane; i < p.D; i += SG) m = max(m, a[base + i]);
    m = subgroupMax(m);
    float s = 0.0;
    for (uint i = lane; i < p.D; i += SG) s += exp(a[base + i] - m);
    const float inv = 1.0 / subgroupAdd(s);
    for (uint i = lane; i < p.D; i += SG) o[base + i] = exp(a[base + i] - m) * inv;
  } else {
    float s = 0.0;
    for (uint i = lane; i < p.D; i += SG) s = fma(a[base + i], b[base + i], s);
    s = subgroupAdd(s);
    for (uint i = lane; i < p.D; i += SG) o[base + i] = a[base + i] * (b[base + i] - s);
  }
}
