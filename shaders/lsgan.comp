#version 450
// The least-squares GAN loss's elements (kernels/lsgan.hpp): per score the square (s − target)²,
// summed afterwards by reduce.comp, and the gradient grad += grad_scale · 2 (s − target), where
// grad_scale is weight / n.
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer S_ { float scores[]; };
layout(std430, binding = 1) writeonly buffer Term_ { float term[]; };
layout(std430, binding = 2) buffer G_ { float grad[]; };

layout(push_constant) uniform Push {
  uint n, has_grad;
  float target, grad_scale;
}
p;

void main() {
  const uint i = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * 256u;
  if (i >= p.n) return;
  const float d = scores[i] - p.target;
  term[i] = d * d;
  if (p.has_grad != 0u) grad[i] += p.grad_scale * 2.0 * d;
}
