#version 450
// Copy (or add) `outer` blocks of `chunk` contiguous floats between two strided layouts:
// dst[dst_off + o*dst_stride + e] (+)= src[src_off + o*src_stride + e], e < chunk. Concat, slice
// and their gradients along any dim are this with the tensor viewed as [outer, dim, inner]
// (kernels/concat.hpp).
layout(local_size_x = 256) in;

layout(std430, binding = 0) readonly buffer Src_ { float src[]; };
layout(std430, binding = 1) buffer Dst_ { float dst[]; };

layout(push_constant) uniform Push {
  uint n, chunk, src_stride, dst_stride, src_off, dst_off, accumulate;
}
p;

void main() {
  const uint i = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * 256;
  if (i >= p.n) return;
  const uint o = i / p.chunk, e = i % p.chunk;
  const float v = src[p.src_off + o * p.src_stride + e];
  const uint at = p.dst_off + o * p.dst_stride + e;
  if (p.accumulate != 0)
    dst[at] += v;
  else
    dst[at] = v;
}
