#version 450
// One GRU time step for one layer, fused: the recurrent GEMV h·W_hh (all three gates), optionally
// the input projection x·W_ih (single-step mode; sequence mode precomputes it for all steps with
// one GEMM), the gate math and the new hidden state. PyTorch semantics, gate order r, z, n:
//   r = σ(x_r + W_hr h + b_hr)        x_g = W_ig x + b_ig
//   z = σ(x_z + W_hz h + b_hz)
//   n = tanh(x_n + r ⊙ (W_hn h + b_hn))
//   h' = (1 − z) ⊙ n + z ⊙ h
// Weights are packed K-major: w_ih [In, 3H], w_hh [H, 3H] (columns r | z | n), bias [6H] = b_ih | b_hh.
//
// Same shape as gemm.comp's GEMV path: a workgroup is one subgroup; lane l owns hidden columns
// j0 + l + SG*t (t < TN) of all three gates, so every weight load is SG consecutive floats; the
// TB batch rows of h (and x) are loaded SG at a time and handed out with subgroup shuffles.
// h_prev and h_out may be different ranges of one buffer (sequence mode: out[t-1] -> out[t]);
// they never overlap.
// Inner loops over SG/TB/TN are unrolled without breaks: lavapipe silently ends all loops of an
// invocation after 65535 back-edges in total, so only the k0 loops may iterate (H/SG + In/SG).
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_shuffle : require
#extension GL_EXT_control_flow_attributes : require
#extension GL_GOOGLE_include_directive : require
#include "activations.glsl"

layout(constant_id = 0) const uint SG = 8;  // lanes = subgroup size
layout(constant_id = 1) const uint TB = 1;  // batch rows per workgroup
layout(constant_id = 2) const uint TN = 4;  // hidden columns per lane
layout(local_size_x_id = 0) in;

layout(std430, binding = 0) readonly buffer X_ { float x[]; };      // x_t [B, In] or xp [., 3H]
layout(std430, binding = 1) readonly buffer Wih_ { float w_ih[]; };  // [In, 3H]
layout(std430, binding = 2) readonly buffer Whh_ { float w_hh[]; };  // [H, 3H]
layout(std430, binding = 3) readonly buffer Bias_ { float bias[]; }; // [6H]
layout(std430, binding = 4) readonly buffer Hp_ { float hp[]; };     // h_prev [B, H]
layout(std430, binding = 5) writeonly buffer Ho_ { float ho[]; };    // h_out [B, H]
layout(std430, binding = 6) writeonly buffer Hl_ { float hl[]; };    // copy of h_out (h_n)
layout(std430, binding = 7) writeonly buffer Act_ { float acts[]; }; // [B, 4H]: r | z | n | hn

layout(push_constant) uniform Push {
  uint B, H, In;
  uint x_off, x_stride;  // row b of x (or xp) starts at x_off + b * x_stride
  uint hp_off, ho_off, hl_off, act_off;
  uint flags;
} p;

#define F_HAS_X 1u      // x is x_t [B, In]: project it here with w_ih (+ b_ih)
#define F_H_ZERO 2u     // h_prev is zero (hp unbound)
#define F_WRITE_LAST 4u  // also write h' to hl
#define F_SAVE_ACTS 8u  // write r, z, n, hn to acts

void main() {
  const uint lane = gl_LocalInvocationID.x;
  const uint b0 = gl_WorkGroupID.y * TB;
  const uint j0 = gl_WorkGroupID.x * SG * TN;
  const uint H = p.H, H3 = 3 * p.H;
  const bool full_n = j0 + SG * TN <= H;
  const bool full_b = b0 + TB <= p.B;

  float ar[TB][TN], az[TB][TN], ahn[TB][TN], axn[TB][TN];
  for (uint b = 0; b < TB; ++b)
    for (uint t = 0; t < TN; ++t) {
      ar[b][t] = 0.0;
      az[b][t] = 0.0;
      ahn[b][t] = 0.0;
      axn[b][t] = 0.0;
    }

  // Recurrent part: h·W_hh for the r, z and n columns.
  if ((p.flags & F_H_ZERO) == 0) {
    for (uint k0 = 0; k0 < H; k0 += SG) {
      const uint kn = min(SG, H - k0);
      float hv[TB];
      for (uint b = 0; b < TB; ++b)
        hv[b] = (lane < kn && (full_b || b0 + b < p.B)) ? hp[p.hp_off + (b0 + b) * H + k0 + lane]
                                                        : 0.0;
      [[unroll]] for (uint j = 0; j < SG; ++j) {  // no break: unrolled (see top)
        const uint row = (k0 + j) * H3;
        float wr[TN], wz[TN], wn[TN];
        for (uint t = 0; t < TN; ++t) {
          const uint n = j0 + lane + SG * t;
          const bool ok = j < kn && (full_n || n < H);
          wr[t] = ok ? w_hh[row + n] : 0.0;
          wz[t] = ok ? w_hh[row + H + n] : 0.0;
          wn[t] = ok ? w_hh[row + 2 * H + n] : 0.0;
        }
        for (uint b = 0; b < TB; ++b) {
          const float hb = subgroupShuffle(hv[b], j);
          for (uint t = 0; t < TN; ++t) {
            ar[b][t] = fma(hb, wr[t], ar[b][t]);
            az[b][t] = fma(hb, wz[t], az[b][t]);
            ahn[b][t] = fma(hb, wn[t], ahn[b][t]);
          }
        }
      }
    }
  }

  // Input projection (single-step mode): x·W_ih, r and z summed into the same accumulators.
  if ((p.flags & F_HAS_X) != 0) {
    for (uint k0 = 0; k0 < p.In; k0 += SG) {
      const uint kn = min(SG, p.In - k0);
      float xv[TB];
      for (uint b = 0; b < TB; ++b)
        xv[b] = (lane < kn && (full_b || b0 + b < p.B))
                    ? x[p.x_off + (b0 + b) * p.x_stride + k0 + lane]
                    : 0.0;
      [[unroll]] for (uint j = 0; j < SG; ++j) {  // no break: unrolled (see top)
        const uint row = (k0 + j) * H3;
        float wr[TN], wz[TN], wn[TN];
        for (uint t = 0; t < TN; ++t) {
          const uint n = j0 + lane + SG * t;
          const bool ok = j < kn && (full_n || n < H);
          wr[t] = ok ? w_ih[row + n] : 0.0;
          wz[t] = ok ? w_ih[row + H + n] : 0.0;
          wn[t] = ok ? w_ih[row + 2 * H + n] : 0.0;
        }
        for (uint b = 0; b < TB; ++b) {
          const float xb = subgroupShuffle(xv[b], j);
          for (uint t = 0; t < TN; ++t) {
            ar[b][t] = fma(xb, wr[t], ar[b][t]);
            az[b][t] = fma(xb, wz[t], az[b][t]);
            axn[b][t] = fma(xb, wn[t], axn[b][t]);
          }
        }
      }
    }
  }

  const bool has_x = (p.flags & F_HAS_X) != 0;
  for (uint b = 0; b < TB; ++b) {
    const uint bb = b0 + b;
    if (bb >= p.B) break;
    for (uint t = 0; t < TN; ++t) {
      const uint n = j0 + lane + SG * t;
      if (n >= H) continue;
      float xr, xz, xn;
      if (has_x) {
        xr = bias[n];
        xz = bias[H + n];
        xn = axn[b][t] + bias[2 * H + n];
      } else {
        const uint base = p.x_off + bb * p.x_stride;
        xr = x[base + n];
        xz = x[base + H + n];
        xn = x[base + 2 * H + n];
      }
      const float r = sigmoid_f(xr + (ar[b][t] + bias[H3 + n]));
      const float z = sigmoid_f(xz + (az[b][t] + bias[H3 + H + n]));
      const float hn = ahn[b][t] + bias[H3 + 2 * H + n];
      const float nn = tanh_f(xn + r * hn);
      const float hprev = (p.flags & F_H_ZERO) != 0 ? 0.0 : hp[p.hp_off + bb * H + n];
      const float hnew = (1.0 - z) * nn + z * hprev;
      ho[p.ho_off + bb * H + n] = hnew;
      if ((p.flags & F_WRITE_LAST) != 0) hl[p.hl_off + bb * H + n] = hnew;
      if ((p.flags & F_SAVE_ACTS) != 0) {
        const uint a = p.act_off + bb * 4 * H + n;
        acts[a] = r;
        acts[a + H] = z;
        acts[a + 2 * H] = nn;
        acts[a + 3 * H] = hn;
      }
    }
  }
}
