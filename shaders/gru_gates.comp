#version 450
// The GRU's elementwise half (PyTorch gate order r, z, n), after the two products:
//   r = σ(xp_r + gh_r + b_hr)   z = σ(xp_z + gh_z + b_hz)   hn = gh_n + b_hn
//   n = tanh(xp_n + r ⊙ hn)     h' = (1 − z) ⊙ n + z ⊙ h
// xp = W_ih x + b_ih [B,3H]; gh = W_hh h [B,3H] (absent when h = 0). h_out may alias h_prev:
// each invocation reads and writes only its own element.
#extension GL_GOOGLE_include_directive : require
#include "activations.glsl"

layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer XP { float xp[]; };
layout(std430, binding = 1) readonly buffer GH { float gh[]; };
layout(std430, binding = 2) readonly buffer BHH { float b_hh[]; };
layout(std430, binding = 3) readonly buffer HP { float h_prev[]; };
layout(std430, binding = 4) buffer HO { float h_out[]; };
layout(std430, binding = 5) buffer HL { float h_last[]; };
layout(std430, binding = 6) buffer ACTS { float acts[]; };

layout(push_constant) uniform Push {
  uint B, H;
  uint xp_off, gh_off, hp_off, ho_off, hl_off, act_off;
  uint flags;
}
p;

#define HAS_H 1u       // gh and h_prev are given (else h = 0)
#define WRITE_LAST 2u  // also write h' to h_last (the final state of a sequence)
#define SAVE_ACTS 4u   // save r | z | n | hn [B,4H] for the backward pass

void main() {
  const uint i = gl_GlobalInvocationID.x;
  if (i >= p.B * p.H) return;
  const uint b = i / p.H, j = i % p.H, H = p.H;
  const uint x = p.xp_off + b * 3 * H + j;
  const bool has_h = (p.flags & HAS_H) != 0;
  const uint g = p.gh_off + b * 3 * H + j;
  const float ghr = has_h ? gh[g] : 0.0, ghz = has_h ? gh[g + H] : 0.0;
  const float hn = (has_h ? gh[g + 2 * H] : 0.0) + b_hh[2 * H + j];
  const float r = sigmoid_f(xp[x] + ghr + b_hh[j]);
  const float z = sigmoid_f(xp[x + H] + ghz + b_hh[H + j]);
  const float n = tanh_f(xp[x + 2 * H] + r * hn);
  const float h = has_h ? h_prev[p.hp_off + i] : 0.0;
  const float hv = (1.0 - z) * n + z * h;
  h_out[p.ho_off + i] = hv;
  if ((p.flags & WRITE_LAST) != 0) h_last[p.hl_off + i] = hv;
  if ((p.flags & SAVE_ACTS) != 0) {
    const uint a = p.act_off + b * 4 * H + j;
    acts[a] = r;
    acts[a + H] = z;
    acts[a + 2 * H] = n;
    acts[a + 3 * H] = hn;
  }
}
