#version 450
// conv1d gradient helpers (kernels/conv1d.hpp), one invocation per output element, by p.mode:
//   0: dx[b, ci, s] = sum over the padded positions q that read x[s] (q = s + pad_left, plus
//      the whole left/right pad for the edge elements under replicate padding), over co of ci's
//      group and k with q - k*dil = t*stride: w[co, ci, k] * dy[b, co, t]          (overwrite)
//   1: db[co] += sum_{b, t} dy[b, co, t]
//   2: o = w transposed and flipped for the stride-1 dx path: o[ci, c, k] = w[g*Cout_g + c,
//      ci - g*Cin_g, K-1-k], the weight [Cin, Cout_g, K] of the conv that maps dy to dxpad
//   3: fold that conv's output dxpad [B, Cin, tq] (read through binding 0) into dx: dx[s] =
//      dxpad[s + pad_left], plus the whole left/right pad for the edge elements (replicate)
// dx at stride 1 runs as mode 2, then conv1d.comp, then mode 3 (a GEMM-shaped conv instead of a
// gather); mode 0 serves stride > 1. The weight gradient has its own kernel, conv1d_dw.comp.
// Consecutive invocations walk consecutive time steps, so loads are contiguous.
layout(local_size_x = 64) in;

layout(std430, binding = 0) readonly buffer X_ { float x[]; };
layout(std430, binding = 1) readonly buffer W_ { float w[]; };
layout(std430, binding = 2) readonly buffer DY_ { float dy[]; };
layout(std430, binding = 3) buffer Out_ { float o[]; };

layout(push_constant) uniform Push {
  uint Cin, T, Cout, K, Tout;
  uint stride, dilation, pad_left;
  uint cin_g, cout_g;
  uint replicate, has_bias, act;
  uint co_blocks;
  uint mode, n, batch, tq;
}
p;

void main() {
  const uint i = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * 64;
  if (i >= p.n) return;
  float acc = 0.0;
  if (p.mode == 0) {
    const uint s = i % p.T, bc = i / p.T, ci = bc % p.Cin, b = bc / p.Cin;
    const uint grp = ci / p.cin_g, cil = ci % p.cin_g;
    const int q_max = int((p.Tout - 1) * p.stride + (p.K - 1) * p.dilation);  // last read
    int q_lo = int(s + p.pad_left), q_hi = q_lo;
    if (p.replicate != 0 && s == 0) q_lo = 0;
    if (p.replicate != 0 && s == p.T - 1) q_hi = max(q_hi, q_max);
    for (int q = q_lo; q <= q_hi; ++q)
      for (uint k = 0; k < p.K; ++k) {
        const int num = q - int(k * p.dilation);
        if (num < 0) break;
        if (uint(num) % p.stride != 0) continue;
        const uint t = uint(num) / p.stride;
        if (t >= p.Tout) continue;
        for (uint col = 0; col < p.cout_g; ++col) {
          const uint co = grp * p.cout_g + col;
          acc = fma(w[(co * p.cin_g + cil) * p.K + k], dy[(b * p.Cout + co) * p.Tout + t], acc);
        }
      }
    o[i] = acc;
  } else if (p.mode == 2) {
    const uint k = i % p.K, c = (i / p.K) % p.cout_g, ci = i / (p.K * p.cout_g);
    const uint grp = ci / p.cin_g;
    o[i] = w[((grp * p.cout_g + c) * p.cin_g + ci % p.cin_g) * p.K + (p.K - 1 - k)];
  } else if (p.mode == 3) {
    const uint s = i % p.T, row = (i / p.T) * p.tq;
    int q_lo = int(s + p.pad_left), q_hi = q_lo;
    if (p.replicate != 0 && s == 0) q_lo = 0;
    if (p.replicate != 0 && s == p.T - 1) q_hi = max(q_hi, int(p.tq) - 1);
    q_hi = min(q_hi, int(p.tq) - 1);
    for (int q = q_lo; q <= q_hi; ++q) acc += x[row + uint(q)];
    o[i] = acc;
  } else {
    for (uint b = 0; b < p.batch; ++b) {
      const uint drow = (b * p.Cout + i) * p.Tout;
      for (uint t = 0; t < p.Tout; ++t) acc += dy[drow + t];
    }
    o[i] += acc;
  }
}
