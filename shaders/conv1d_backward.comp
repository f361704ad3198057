#version 450
// conv1d gradients (kernels/conv1d.hpp), one invocation per gradient element, chosen by p.mode:
//   0: dx[b, ci, s] = sum over the padded positions q that read x[s] (q = s + pad_left, plus
//      the whole left/right pad for the edge elements under replicate padding), over co of ci's
//      group and k with q - k*dil = t*stride: w[co, ci, k] * dy[b, co, t]          (overwrite)
//   1: dw[co, ci, k] += sum_{b, t} dy[b, co, t] * xpad[b, ci, t*stride + k*dil - pad_left]
//   2: db[co] += sum_{b, t} dy[b, co, t]
// Consecutive invocations walk consecutive s (mode 0) or k (mode 1), so loads are contiguous.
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
  uint mode, n, batch;
} p;

float load_x(uint row, int s) {
  if (s >= 0 && s < int(p.T)) return x[row + uint(s)];
  if (p.replicate != 0) return x[row + uint(clamp(s, 0, int(p.T) - 1))];
  return 0.0;
}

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
  } else if (p.mode == 1) {
    const uint R = p.cin_g * p.K;
    const uint co = i / R, rr = i % R, cil = rr / p.K, k = rr % p.K;
    const uint ci = (co / p.cout_g) * p.cin_g + cil;
    const int off = int(k * p.dilation) - int(p.pad_left);
    for (uint b = 0; b < p.batch; ++b) {
      const uint xrow = (b * p.Cin + ci) * p.T, drow = (b * p.Cout + co) * p.Tout;
      for (uint t = 0; t < p.Tout; ++t)
        acc = fma(dy[drow + t], load_x(xrow, int(t * p.stride) + off), acc);
    }
    o[i] += acc;
  } else {
    for (uint b = 0; b < p.batch; ++b) {
      const uint drow = (b * p.Cout + i) * p.Tout;
      for (uint t = 0; t < p.Tout; ++t) acc += dy[drow + t];
    }
    o[i] += acc;
  }
}
