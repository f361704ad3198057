#version 450
// Mean over the time axis of [B, T, C] features (kernels/mean_time.hpp), one invocation per
// output element, consecutive invocations on consecutive channels (contiguous):
//   mode 0 the mean:     y[b, c] = sum_t x[b, t, c] / T
//   mode 1 its backward: dx[b, t, c] = dy[b, c] / T
layout(local_size_x = 64) in;

layout(std430, binding = 0) readonly buffer In_ { float src[]; };
layout(std430, binding = 1) writeonly buffer Out_ { float dst[]; };

layout(push_constant) uniform Push { uint n, T, C, mode; }
p;

void main() {
  const uint idx = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * 64;
  if (idx >= p.n) return;
  const uint c = idx % p.C;
  if (p.mode == 0) {
    const uint b = idx / p.C;
    float s = 0.0;
    for (uint t = 0; t < p.T; ++t) s += src[(b * p.T + t) * p.C + c];
    dst[idx] = s / float(p.T);
  } else {
    const uint b = idx / (p.C * p.T);
    dst[idx] = src[b * p.C + c] / float(p.T);
  }
}
