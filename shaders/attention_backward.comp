#version 450
// Multi-head attention backward (kernels/attention_backward.hpp), recomputing the scores:
//   mode 0, one workgroup per query row (i, head, batch):
//     s_j = scale q_i·k_j (+ bias) (causal: j > i masked), P = softmax(s) -> P buffer,
//     dP_j = dO_i·v_j, dS_j = P_j (dP_j − Σ P dP) -> dS buffer, dQ_i = scale Σ_j dS_j k_j,
//     and (WRITE_O) the forward output o_i = Σ_j P_j v_j
//   mode 1, one workgroup per key row (j, head, batch), from P and dS:
//     dV_j = Σ_i P_ij dO_i, dK_j = scale Σ_i dS_ij q_i
//   mode 2, one lane per (head, i, j): dbias += Σ_b dS (bias shared by the batch)
// Operands are rows inside tensors: element (b, t, c) of head h at off + b*bs + t*rs + h*dim + c.
// P and dS are [B, heads, Tq, Tk]. Rows of up to MAXT keys live in shared memory; every lane
// loop runs ceil(T / 64) * dim or T * ceil(dim / 64) iterations (lavapipe's 65535 limit).
layout(local_size_x = 64) in;
#define MAXT 1024u

layout(std430, binding = 0) readonly buffer Q_ { float q[]; };
layout(std430, binding = 1) readonly buffer K_ { float k[]; };
layout(std430, binding = 2) readonly buffer V_ { float v[]; };
layout(std430, binding = 3) readonly buffer Bias_ { float bias[]; };
layout(std430, binding = 4) readonly buffer DO_ { float dout[]; };
layout(std430, binding = 5) buffer P_ { float pbuf[]; };
layout(std430, binding = 6) buffer DS_ { float dsbuf[]; };
layout(std430, binding = 7) writeonly buffer DQ_ { float dq[]; };
layout(std430, binding = 8) writeonly buffer DK_ { float dk[]; };
layout(std430, binding = 9) writeonly buffer DV_ { float dv[]; };
layout(std430, binding = 10) buffer DB_ { float dbias[]; };
layout(std430, binding = 11) writeonly buffer O_ { float o[]; };

layout(push_constant) uniform Push {
  uint Tq, Tk, dim, heads, mode, flags;
  uint q_off, q_rs, q_bs, k_off, k_rs, k_bs, v_off, v_rs, v_bs, do_off, do_rs, do_bs;
  uint dq_off, dq_rs, dq_bs, dk_off, dk_rs, dk_bs, dv_off, dv_rs, dv_bs, o_off, o_rs, o_bs;
  float scale;
}
p;

#define HAS_BIAS 1u
#define CAUSAL 2u
#define WRITE_O 4u
#define BATCH (p.flags >> 8)

shared float srow[MAXT];
shared float drow[MAXT];
shared float red[64];

float reduce_sum(float x, uint l) {
  red[l] = x;
  barrier();
  for (uint w = 32u; w > 0u; w >>= 1u) {
    if (l < w) red[l] += red[l + w];
    barrier();
  }
  const float r = red[0];
  barrier();
  return r;
}

float reduce_max(float x, uint l) {
  red[l] = x;
  barrier();
  for (uint w = 32u; w > 0u; w >>= 1u) {
    if (l < w) red[l] = max(red[l], red[l + w]);
    barrier();
  }
  const float r = red[0];
  barrier();
  return r;
}

void main() {
  const uint l = gl_LocalInvocationID.x;
  if (p.mode == 2u) {
    const uint e = gl_GlobalInvocationID.x + gl_WorkGroupID.y * gl_NumWorkGroups.x * 64u;
    const uint per_b = p.heads * p.Tq * p.Tk;
    if (e >= per_b) return;
    float s = 0.0;
    for (uint b = 0u; b < BATCH; ++b) s += dsbuf[b * per_b + e];
    dbias[e] += s;
    return;
  }
  const uint row = gl_WorkGroupID.x, h = gl_WorkGroupID.y, b = gl_WorkGroupID.z;
  const uint hc = h * p.dim;
  if (p.mode == 0u) {
    const uint i = row;
    const uint qb = p.q_off + b * p.q_bs + i * p.q_rs + hc;
    const uint ob = p.do_off + b * p.do_bs + i * p.do_rs + hc;
    const bool causal = (p.flags & CAUSAL) != 0u;
    float mx = -3.402823466e38;
    for (uint j = l; j < p.Tk; j += 64u) {
      const uint kb = p.k_off + b * p.k_bs + j * p.k_rs + hc;
      float s = 0.0;
      for (uint d = 0u; d < p.dim; ++d) s = fma(q[qb + d], k[kb + d], s);
      s *= p.scale;
      if ((p.flags & HAS_BIAS) != 0u) s += bias[(h * p.Tq + i) * p.Tk + j];
      const bool masked = causal && j > i;
      srow[j] = masked ? -3.402823466e38 : s;
      if (!masked) mx = max(mx, s);
    }
    mx = reduce_max(mx, l);
    float sum = 0.0;
    for (uint j = l; j < p.Tk; j += 64u) {
      const bool masked = causal && j > i;
      const float e = masked ? 0.0 : exp(srow[j] - mx);
      srow[j] = e;
      sum += e;
    }
    sum = reduce_sum(sum, l);
    const float inv = sum > 0.0 ? 1.0 / sum : 0.0;
    const uint pb = ((b * p.heads + h) * p.Tq + i) * p.Tk;
    float c = 0.0;
    for (uint j = l; j < p.Tk; j += 64u) {
      const float P = srow[j] * inv;
      srow[j] = P;
      pbuf[pb + j] = P;
      const uint vb = p.v_off + b * p.v_bs + j * p.v_rs + hc;
      float dP = 0.0;
      for (uint d = 0u; d < p.dim; ++d) dP = fma(dout[ob + d], v[vb + d], dP);
      drow[j] = dP;
      c = fma(P, dP, c);
    }
    c = reduce_sum(c, l);
    for (uint j = l; j < p.Tk; j += 64u) {
      const float dS = srow[j] * (drow[j] - c);
      drow[j] = dS;
      dsbuf[pb + j] = dS;
    }
    barrier();
    const bool write_o = (p.flags & WRITE_O) != 0u;
    for (uint d = l; d < p.dim; d += 64u) {
      float acc = 0.0, acc_o = 0.0;
      for (uint j = 0u; j < p.Tk; ++j) {
        const uint kb = p.k_off + b * p.k_bs + j * p.k_rs + hc;
        acc = fma(drow[j], k[kb + d], acc);
        if (write_o) acc_o = fma(srow[j], v[p.v_off + b * p.v_bs + j * p.v_rs + hc + d], acc_o);
      }
      dq[p.dq_off + b * p.dq_bs + i * p.dq_rs + hc + d] = p.scale * acc;
      if (write_o) o[p.o_off + b * p.o_bs + i * p.o_rs + hc + d] = acc_o;
    }
  } else {
    const uint j = row;
    for (uint i = l; i < p.Tq; i += 64u) {
      const uint pi = ((b * p.heads + h) * p.Tq + i) * p.Tk + j;
      srow[i] = pbuf[pi];
      drow[i] = dsbuf[pi];
    }
    barrier();
    for (uint d = l; d < p.dim; d += 64u) {
      float av = 0.0, ak = 0.0;
      for (uint i = 0u; i < p.Tq; ++i) {
        av = fma(srow[i], dout[p.do_off + b * p.do_bs + i * p.do_rs + hc + d], av);
        ak = fma(drow[i], q[p.q_off + b * p.q_bs + i * p.q_rs + hc + d], ak);
      }
      dv[p.dv_off + b * p.dv_bs + j * p.dv_rs + hc + d] = av;
      dk[p.dk_off + b * p.dk_bs + j * p.dk_rs + hc + d] = p.scale * ak;
    }
  }
}
