#version 450
// The VAE's sampling step (kernels/reparameterize.hpp), one invocation per element of z:
//   z[b, s] = mu + temperature * exp(0.5 logvar) * eps[b, s], with stats [B, 2S] = mu | logvar
layout(local_size_x = 64) in;

layout(std430, binding = 0) readonly buffer Stats_ { float stats[]; };
layout(std430, binding = 1) readonly buffer Eps_ { float eps[]; };
layout(std430, binding = 2) writeonly buffer Z_ { float z[]; };

layout(push_constant) uniform Push {
  uint n, S;
  float temperature;
}
p;

void main() {
  const uint idx = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * 64u;
  if (idx >= p.n) return;
  const uint s = idx % p.S, b = idx / p.S;
  const float mu = stats[b * 2u * p.S + s], lv = stats[b * 2u * p.S + p.S + s];
  z[idx] = mu + p.temperature * exp(0.5 * lv) * eps[idx];
}
