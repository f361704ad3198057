#version 450
// philox_fill (kernels/philox.hpp), one lane per item and block of 4 words: element (b, s) of
// out [B, S] from word s % 4 of item b's block s / 4, as the word itself, its uniform or its
// normal (p.draw 0, 1, 2). out is declared as words so every bit pattern is stored as it is.
#extension GL_GOOGLE_include_directive : require
#include "philox.glsl"
layout(local_size_x = 64) in;

layout(std430, binding = 0) readonly buffer Keys_ { uvec4 keys[]; };
layout(std430, binding = 1) writeonly buffer Out_ { uint words[]; };

layout(push_constant) uniform Push { uint B, S, frame, purpose, draw; }
p;

void main() {
  const uint idx = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * 64u;
  const uint blocks = (p.S + 3u) / 4u;
  if (idx >= p.B * blocks) return;
  const uint b = idx / blocks, block = idx % blocks;
  const uvec4 w = philox_draw(keys[b], p.frame, block, p.purpose);
  const vec4 normals = p.draw == 2u ? philox_normals(w) : vec4(0.0);
  for (uint i = 0u; i < 4u && block * 4u + i < p.S; ++i) {
    uint v = w[i];
    if (p.draw == 1u) v = floatBitsToUint(philox_uniform(w[i]));
    if (p.draw == 2u) v = floatBitsToUint(normals[i]);
    words[b * p.S + block * 4u + i] = v;
  }
}
