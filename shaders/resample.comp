#version 450
// Linear resampling along the time axis of [B, T, C] features (kernels/resample.hpp), one
// invocation per output element, consecutive invocations on consecutive channels (contiguous):
//   mode 0 the resampling: y[b, i, c] = (1 - w) x[b, j0, c] + w x[b, j1, c] at u = i * ratio
//                          clamped to [0, Tin - 1], j0 = floor(u), j1 = min(j0 + 1, Tin - 1)
//   mode 1 its backward:   dx[b, j, c] = sum over the outputs i with j0 = j of (1 - w) dy, plus
//                          those with j1 = j of w dy (a gather: no atomics)
layout(local_size_x = 64) in;

layout(std430, binding = 0) readonly buffer In_ { float src[]; };
layout(std430, binding = 1) writeonly buffer Out_ { float dst[]; };

layout(push_constant) uniform Push {
  uint n, Tin, Tout, C, mode;
  float ratio;    // input frames per output frame: rate_in / rate_out
  uint num, den;  // the same ratio as an exact fraction num / den, or den = 0 if it has none
}
p;

// Output frame i's interpolation: j0, j1, weight of j1 (kernels/resample.cpp's
// resample_position is the same arithmetic). With an exact fraction u = i*num/den is split into
// integer and fractional parts exactly (i*num fits 32 bits, checked on the host).
void position(uint i, out uint j0, out uint j1, out float w) {
  if (p.den != 0) {
    const uint q = i * p.num;
    j0 = q / p.den;
    w = float(q % p.den) / float(p.den);
    if (j0 >= p.Tin - 1) {
      j0 = p.Tin - 1;
      w = 0.0;
    }
  } else {
    const float u = min(float(i) * p.ratio, float(p.Tin - 1));
    j0 = min(uint(u), p.Tin - 1);
    w = u - float(j0);
  }
  j1 = min(j0 + 1, p.Tin - 1);
}

void main() {
  const uint idx = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * 64;
  if (idx >= p.n) return;
  const uint c = idx % p.C;
  if (p.mode == 0) {
    const uint bi = idx / p.C, i = bi % p.Tout, b = bi / p.Tout;
    uint j0, j1;
    float w;
    position(i, j0, j1, w);
    const float a = src[(b * p.Tin + j0) * p.C + c], e = src[(b * p.Tin + j1) * p.C + c];
    dst[idx] = (1.0 - w) * a + w * e;
  } else {
    const uint bj = idx / p.C, j = bj % p.Tin, b = bj / p.Tin;
    // Outputs whose u lies in [j - 1, j + 1], widened by one for rounding; the last input frame
    // also takes every output clamped onto it.
    const float lo = (float(j) - 1.0) / p.ratio, hi = (float(j) + 1.0) / p.ratio;
    const uint i_lo = lo <= 1.0 ? 0u : uint(lo) - 1u;
    const uint i_hi = j + 1 >= p.Tin ? p.Tout - 1 : min(p.Tout - 1, uint(hi) + 1u);
    float s = 0.0;
    for (uint i = i_lo; i <= i_hi; ++i) {
      uint j0, j1;
      float w;
      position(i, j0, j1, w);
      const float g = src[(b * p.Tout + i) * p.C + c];
      if (j0 == j) s += (1.0 - w) * g;
      if (j1 == j) s += w * g;
    }
    dst[idx] = s;
  }
}
