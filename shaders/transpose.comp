#version 450
// y[b, c, r, e] = x[b, r, c, e] (kernels/transpose.hpp).
//   inner == 1: one workgroup per 8 x 8 tile of [rows, cols], staged through shared memory so
//               the loads (along c) and the stores (along r) are both 8 consecutive floats;
//   inner > 1:  one invocation per element, e fastest, contiguous on both sides already.
layout(local_size_x = 8, local_size_y = 8) in;

layout(std430, binding = 0) readonly buffer X_ { float x[]; };
layout(std430, binding = 1) writeonly buffer Y_ { float y[]; };

layout(push_constant) uniform Push {
  uint rows, cols, inner, tiles_c, n;
} p;

shared float tile[8][9];

void main() {
  const uint lx = gl_LocalInvocationID.x, ly = gl_LocalInvocationID.y;
  const uint wg = gl_WorkGroupID.x + gl_WorkGroupID.y * gl_NumWorkGroups.x;
  if (p.inner > 1u) {
    const uint i = wg * 64u + ly * 8u + lx;  // output index
    if (i >= p.n) return;
    const uint e = i % p.inner, q = i / p.inner;  // q = (b * cols + c) * rows + r
    const uint r = q % p.rows, bc = q / p.rows;
    const uint c = bc % p.cols, b = bc / p.cols;
    y[i] = x[((b * p.rows + r) * p.cols + c) * p.inner + e];
    return;
  }
  const uint tr = wg / p.tiles_c, tc = wg % p.tiles_c;
  const uint base = gl_WorkGroupID.z * p.rows * p.cols;
  const bool live = tr * 8u < p.rows;  // the last row of workgroups may run past the tiles
  uint r = tr * 8u + ly, c = tc * 8u + lx;
  if (live && r < p.rows && c < p.cols) tile[ly][lx] = x[base + r * p.cols + c];
  barrier();
  r = tr * 8u + lx;
  c = tc * 8u + ly;
  if (live && r < p.rows && c < p.cols) y[base + c * p.rows + r] = tile[lx][ly];
}
