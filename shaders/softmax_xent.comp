#version 450
// softmax_xent (kernels/softmax_xent.hpp), one subgroup per row n, its lanes over the classes:
// the row's maximum (subgroupMax) and Σ = Σ_c exp(l_c − max) (subgroupAdd), so no barrier;
//   rows[n] = (max − l[t]) + log Σ,
//   with -DGRAD  dlogits[n, c] += scale · (exp(l_c − max) / Σ − [c == t]).
// A target that is not an integer in [0, C) is never used as an index: its row's loss is NaN
// and its dlogits row is left as it was. The CPU reference computes the same in double.
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_arithmetic : require

layout(constant_id = 0) const uint SG = 8;
layout(local_size_x_id = 0) in;

layout(std430, binding = 0) readonly buffer Logits_ { float logits[]; };
layout(std430, binding = 1) readonly buffer Targets_ { float targets[]; };
layout(std430, binding = 2) writeonly buffer Rows_ { float rows[]; };
#if defined(GRAD)
layout(std430, binding = 3) buffer DLogits_ { float dlogits[]; };
#endif

layout(push_constant) uniform Push {
  uint N, C;
  float scale;
}
p;

void main() {
  const uint n = gl_WorkGroupID.x + gl_WorkGroupID.y * gl_NumWorkGroups.x;
  if (n >= p.N) return;
  const uint lane = gl_LocalInvocationID.x, base = n * p.C;
  float m = logits[base];  // every lane has class 0, so no lane's maximum starts empty
  for (uint c = lane; c < p.C; c += SG) m = max(m, logits[base + c]);
  m = subgroupMax(m);
  float s = 0.0;
  for (uint c = lane; c < p.C; c += SG) s += exp(logits[base + c] - m);
  s = subgroupAdd(s);
  const float t = targets[n];
  const bool valid = t >= 0.0 && t < float(p.C) && t == floor(t);
  const uint target = valid ? uint(t) : 0u;
  // (max − l[t]) + log Σ: exact where the target is the maximum, however large the logits (lse
  // itself would round log Σ to the maximum's ulp)
  if (lane == 0u)
    rows[n] = valid ? (m - logits[base + target]) + log(s) : uintBitsToFloat(0x7FC00000u);
#if defined(GRAD)
  if (!valid) return;
  for (uint c = lane; c < p.C; c += SG)
    dlogits[base + c] += p.scale * (exp(logits[base + c] - m) / s - (c == target ? 1.0 : 0.0));
#endif
}
