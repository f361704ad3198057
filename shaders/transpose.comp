#version 450
// y[b, c, r] = x[b, r, c] (kernels/transpose.hpp). One workgroup per 8 x 8 tile, staged through
// shared memory so both the loads (along c) and the stores (along r) are 8 consecutive floats.
layout(local_size_x = 8, local_size_y = 8) in;

layout(std430, binding = 0) readonly buffer X_ { float x[]; };
layout(std430, binding = 1) writeonly buffer Y_ { float y[]; };

layout(push_constant) uniform Push {
  uint rows, cols, tiles_c;
} p;

shared float tile[8][9];

void main() {
  const uint t = gl_WorkGroupID.x + gl_WorkGroupID.y * gl_NumWorkGroups.x;
  const uint tr = t / p.tiles_c, tc = t % p.tiles_c;
  const uint lx = gl_LocalInvocationID.x, ly = gl_LocalInvocationID.y;
  const uint base = gl_WorkGroupID.z * p.rows * p.cols;
  const bool live = tr * 8u < p.rows;  // the last row of workgroups may run past the tiles
  uint r = tr * 8u + ly, c = tc * 8u + lx;
  if (live && r < p.rows && c < p.cols) tile[ly][lx] = x[base + r * p.cols + c];
  barrier();
  r = tr * 8u + lx;
  c = tc * 8u + ly;
  if (live && r < p.rows && c < p.cols) y[base + c * p.rows + r] = tile[lx][ly];
}
