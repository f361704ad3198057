#version 450
// Sum reduction (kernels/reduce.hpp), deterministic: workgroup g sums elements
// [g * per_group, (g + 1) * per_group) of x (from x_off) with a fixed per-lane order and a
// shared-memory tree, and writes scale * sum to y[y_off + g] (or adds it, with ACCUMULATE).
// Pass 1 runs many groups into a partials buffer, pass 2 one group over the partials; each lane
// runs per_group / 256 loads, so lavapipe's 65535-iteration loop limit is never near.
//   mode 0: sum x      mode 1: sum x * x
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer X_ { float x[]; };
layout(std430, binding = 1) buffer Y_ { float y[]; };

layout(push_constant) uniform Push {
  uint n, x_off, y_off, per_group, mode, accumulate;
  float scale;
}
p;

shared float part[256];

void main() {
  const uint g = gl_WorkGroupID.x, l = gl_LocalInvocationID.x;
  const uint begin = g * p.per_group, end = min(begin + p.per_group, p.n);
  float s = 0.0;
  for (uint i = begin + l; i < end; i += 256u) {
    const float v = x[p.x_off + i];
    s += p.mode == 1u ? v * v : v;
  }
  part[l] = s;
  barrier();
  for (uint w = 128u; w > 0u; w >>= 1u) {
    if (l < w) part[l] += part[l + w];
    barrier();
  }
  if (l == 0u) {
    const float r = part[0] * p.scale;
    y[p.y_off + g] = p.accumulate != 0u ? y[p.y_off + g] + r : r;
  }
}
