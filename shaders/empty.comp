#version 450
// Does nothing: `casg bench kernels` times it to measure the cost of one dispatch.
layout(local_size_x = 1) in;
layout(std430, binding = 0) readonly buffer Dummy { float d[]; };
void main() {}
