#version 450
// Cosine loss per row (train/losses.hpp), one 64-lane workgroup per row of D floats:
//   term[r] = 1 − cos,  cos = p·t / (max(‖p‖, eps) max(‖t‖, eps))
//   grad p  = scale · (cos p / (‖p‖ max(‖p‖, eps)) · [‖p‖ > eps] − t / (np nt))
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer P_ { float pr[]; };
layout(std430, binding = 1) readonly buffer T_ { float tg[]; };
layout(std430, binding = 2) writeonly buffer Term_ { float term[]; };
layout(std430, binding = 3) buffer G_ { float grad[]; };

layout(push_constant) uniform Push {
  uint rows, D, flags;
  float scale, eps;
}
p;

#define HAS_GRAD 2u
#define ACCUMULATE 4u

shared vec3 part[64];

void main() {
  const uint row = gl_WorkGroupID.x + gl_WorkGroupID.y * gl_NumWorkGroups.x;
  if (row >= p.rows) return;  // uniform per workgroup
  const uint l = gl_LocalInvocationID.x, base = row * p.D;
  vec3 s = vec3(0.0);  // p·t, p·p, t·t
  for (uint i = l; i < p.D; i += 64u) {
    const float a = pr[base + i], b = tg[base + i];
    s += vec3(a * b, a * a, b * b);
  }
  part[l] = s;
  barrier();
  for (uint w = 32u; w > 0u; w >>= 1u) {
    if (l < w) part[l] += part[l + w];
    barrier();
  }
  const vec3 tot = part[0];
  const float lp = sqrt(tot.y), lt = sqrt(tot.z);
  const float np_ = max(lp, p.eps), nt = max(lt, p.eps);
  const float c = tot.x / (np_ * nt);
  if (l == 0u) term[row] = 1.0 - c;
  if ((p.flags & HAS_GRAD) == 0u) return;
  const float kp = lp > p.eps ? c / (lp * lp) : 0.0;
  for (uint i = l; i < p.D; i += 64u) {
    const float g = p.scale * (kp * pr[base + i] - tg[base + i] / (np_ * nt));
    grad[base + i] = (p.flags & ACCUMULATE) != 0u ? grad[base + i] + g : g;
  }
}
