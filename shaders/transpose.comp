#version 450
// y[b, c, r, e] = x[b, r, c, e] (kernels/transpose.hpp); y has out_rows >= rows rows per
// (b, c), the ones past `rows` untouched.
//   inner == 1: one workgroup per 8 x 8 tile of [rows, cols], staged through shared memory so
//               the loads (along c) and the stores (along r) are both 8 consecutive floats;
//   inner > 1:  one invocation per element, e fastest, contiguous on both sides already.
layout(local_size_x = 8, local_size_y = 8) in;

layout(std430, binding = 0) readonly buffer X_ { float x[]; };
layout(std430, binding = 1) writeonly buffer Y_ { float y[]; };

layout(push_constant) uniform Push { uint rows, cols, inner, tiles_c, n, out_rows; }
p;

shared float tile[8][9];

void main() {
  const uint lx = gl_LocalInvocationID.x, ly = gl_LocalInvocationID.y;
  const uint wg = gl_WorkGroupID.x + gl_WorkGroupID.y * gl_NumWorkGroups.x;
  if (p.inner > 1u) {
    const uint i = wg * 64u + ly * 8u + lx;  // input index: consecutive lanes, consecutive e
    if (i >= p.n) return;
    const uint e = i % p.inner, q = i / p.inner;  // q = (b * rows + r) * cols + c
    const uint c = q % p.cols, br = q / p.cols;
    const uint r = br % p.rows, b = br / p.rows;
    y[((b * p.cols + c) * p.out_rows + r) * p.inner + e] = x[i];
    return;
  }
  const uint tr = wg / p.tiles_c, tc = wg % p.tiles_c;
  const uint base = gl_WorkGroupID.z * p.rows * p.cols,
             obase = gl_WorkGroupID.z * p.out_rows * p.cols;
  const bool live = tr * 8u < p.rows;  // the last row of workgroups may run past the tiles
  uint r = tr * 8u + ly, c = tc * 8u + lx;
  if (live && r < p.rows && c < p.cols) tile[ly][lx] = x[base + r * p.cols + c];
  barrier();
  r = tr * 8u + lx;
  c = tc * 8u + ly;
  if (live && r < p.rows && c < p.cols) y[obase + c * p.out_rows + r] = tile[lx][ly];
}
