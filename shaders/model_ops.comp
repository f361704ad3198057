#version 450
// Small ops of the CASG model (kernels/model_ops.hpp), one invocation per output element:
//   mode 0 transpose:   y[b, c, r] = x[b, r, c] for x [B, R, C] (time-major <-> channel-major)
//   mode 1 reparameterise: z[b, s] = mu + temperature * exp(0.5 logvar) * eps[b, s], with
//                       x [B, 2S] = mu | logvar
layout(local_size_x = 64) in;

layout(std430, binding = 0) readonly buffer X_ { float x[]; };
layout(std430, binding = 1) readonly buffer Aux_ { float aux[]; };
layout(std430, binding = 2) writeonly buffer Y_ { float y[]; };

layout(push_constant) uniform Push {
  uint mode, n, R, C;
  float temperature;
}
p;

void main() {
  const uint idx = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * 64u;
  if (idx >= p.n) return;
  if (p.mode == 0u) {
    const uint r = idx % p.R, bc = idx / p.R, c = bc % p.C, b = bc / p.C;
    y[idx] = x[(b * p.R + r) * p.C + c];
  } else {
    const uint S = p.C, s = idx % S, b = idx / S;
    const float mu = x[b * 2u * S + s], lv = x[b * 2u * S + S + s];
    y[idx] = mu + p.temperature * exp(0.5 * lv) * aux[idx];
  }
}
