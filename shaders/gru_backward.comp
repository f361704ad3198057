#version 450
// The GRU's gate backward for one step (kernels/gru_backward.hpp), one lane per (b, j):
//   dH = dout + dh_in                       (dh_in absent at the last step without dh_n)
//   dn = dH (1 − z)   dz = dH (h − n)   da_n = dn (1 − n²)   da_r = da_n hn r (1 − r)
//   da_z = dz z (1 − z)
//   dxp = [da_r | da_z | da_n]  dgh = [da_r | da_z | r da_n]   dh_out = dH z
// gates hold r | z | n | hn [B, 4H] as the forward saved them; h_prev absent means h = 0.
// dh_out may alias dh_in (each lane reads and writes only its own element).
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer DO_ { float dout[]; };
layout(std430, binding = 1) readonly buffer DHI_ { float dh_in[]; };
layout(std430, binding = 2) readonly buffer G_ { float gates[]; };
layout(std430, binding = 3) readonly buffer HP_ { float h_prev[]; };
layout(std430, binding = 4) writeonly buffer DXP_ { float dxp[]; };
layout(std430, binding = 5) writeonly buffer DGH_ { float dgh[]; };
layout(std430, binding = 6) buffer DHO_ { float dh_out[]; };

layout(push_constant) uniform Push {
  uint B, H;
  uint do_off, dhi_off, g_off, hp_off, dxp_off, dgh_off, dho_off;
  uint flags;
}
p;

#define HAS_DH 1u    // dh_in given
#define HAS_H 2u     // h_prev given
#define WRITE_DH 4u  // write dh_out

void main() {
  const uint i = gl_GlobalInvocationID.x;
  if (i >= p.B * p.H) return;
  const uint b = i / p.H, j = i % p.H, H = p.H;
  const uint a = p.g_off + b * 4u * H + j;
  const float r = gates[a], z = gates[a + H], n = gates[a + 2u * H], hn = gates[a + 3u * H];
  const float h = (p.flags & HAS_H) != 0u ? h_prev[p.hp_off + i] : 0.0;
  const float dH = dout[p.do_off + i] + ((p.flags & HAS_DH) != 0u ? dh_in[p.dhi_off + i] : 0.0);
  const float dn = dH * (1.0 - z), dz = dH * (h - n);
  const float da_n = dn * (1.0 - n * n);
  const float da_r = da_n * hn * r * (1.0 - r);
  const float da_z = dz * z * (1.0 - z);
  const uint x = p.dxp_off + b * 3u * H + j, g = p.dgh_off + b * 3u * H + j;
  dxp[x] = da_r;
  dxp[x + H] = da_z;
  dxp[x + 2u * H] = da_n;
  dgh[g] = da_r;
  dgh[g + H] = da_z;
  dgh[g + 2u * H] = r * da_n;
  if ((p.flags & WRITE_DH) != 0u) dh_out[p.dho_off + i] = dH * z;
}
