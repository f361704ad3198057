#version 450
// mdn_sample (kernels/mdn.hpp), one lane per item b and block of 4 dims. Each lane chooses its
// item's component itself, in the CPU reference's order of float operations: at temperature 0
// the first largest logit; above it, the first component whose running sum of
// exp((l − max) / T) passes u · total, u the uniform of word 0 of the component draw. Then
// out = μ + T σ ε per dim, ε the block's Philox normals.
#extension GL_GOOGLE_include_directive : require
#include "philox.glsl"
#include "mdn.glsl"
layout(local_size_x = 64) in;

layout(std430, binding = 0) readonly buffer Head_ { float head[]; };
layout(std430, binding = 1) readonly buffer Keys_ { uvec4 keys[]; };
layout(std430, binding = 2) writeonly buffer Out_ { float samples[]; };

layout(push_constant) uniform Push {
  uint B, K, D, frame;
  float log_sigma_min, log_sigma_max, temperature;
  uint component_purpose, normal_purpose;
}
p;

uint choose_component(uint h, uvec4 key_row) {
  float m = head[h];
  uint best = 0u;
  for (uint k = 1u; k < p.K; ++k)
    if (head[h + k] > m) m = head[h + k], best = k;
  if (p.temperature == 0.0) return best;
  float total = 0.0;
  for (uint k = 0u; k < p.K; ++k) total += exp((head[h + k] - m) / p.temperature);
  const uvec4 w = philox_draw(key_row, p.frame, 0u, p.component_purpose);
  const float target = philox_uniform(w.x) * total;
  float running = 0.0;
  for (uint k = 0u; k < p.K; ++k) {
    running += exp((head[h + k] - m) / p.temperature);
    if (running > target) return k;
  }
  return p.K - 1u;
}

void main() {
  const uint idx = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * 64u;
  const uint blocks = (p.D + 3u) / 4u;
  if (idx >= p.B * blocks) return;
  const uint b = idx / blocks, block = idx % blocks, h = b * mdn_width(p.K, p.D);
  const uvec4 key_row = keys[b];
  const uint k = choose_component(h, key_row);
  const vec4 eps = p.temperature == 0.0
                       ? vec4(0.0)
                       : philox_normals(philox_draw(key_row, p.frame, block, p.normal_purpose));
  for (uint i = 0u; i < 4u && block * 4u + i < p.D; ++i) {
    const uint d = block * 4u + i;
    const float mu = head[h + mdn_mean_at(p.K, p.D, k, d)];
    const float ls =
        mdn_log_sigma(head[h + mdn_raw_at(p.K, p.D, k, d)], p.log_sigma_min, p.log_sigma_max);
    samples[b * p.D + d] = p.temperature == 0.0 ? mu : mu + p.temperature * exp(ls) * eps[i];
  }
}
