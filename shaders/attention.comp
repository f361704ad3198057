#version 450
// Fused multi-head attention, one workgroup per (query-row block of TQ rows, head, batch):
//   O = softmax(scale · Q Kᵀ + bias[h] + causal mask) · V
// with an online (streaming) softmax over key blocks of SG keys, so scores never leave
// registers and any Tk works without padding.
//
// Rows are addressed with element offsets and strides so Q, K and V may be column blocks of one
// fused QKV projection: element (b, t, h*dim + d) of Q is q[q_off + b*q_bs + t*q_rs + h*dim + d].
// The causal mask is top-left aligned (key j is visible to query i iff j <= i), as
// torch.nn.functional.scaled_dot_product_attention(is_causal=True).
//
// Lanes own head dimensions d = lane + SG*c (c < DL), so every load of a Q, K or V row is SG
// consecutive floats; a score is a subgroupAdd of the lanes' partial dot products, parked in the
// lane that owns that key; the P·V update hands each key's probability out with a shuffle.
// Loops over SG/TQ/DL are unrolled without breaks: lavapipe silently ends all loops of an
// invocation after 65535 back-edges in total, so only the key-block loop iterates (Tk / SG).
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_arithmetic : require
#extension GL_KHR_shader_subgroup_shuffle : require
#extension GL_EXT_control_flow_attributes : require

layout(constant_id = 0) const uint SG = 8;  // lanes = subgroup size
layout(constant_id = 1) const uint TQ = 4;  // query rows per workgroup (the tuned tile)
layout(constant_id = 2) const uint DL = 8;  // head dims per lane, ceil(dim / SG)
layout(local_size_x_id = 0) in;

layout(std430, binding = 0) readonly buffer Q_ { float q[]; };
layout(std430, binding = 1) readonly buffer K_ { float k[]; };
layout(std430, binding = 2) readonly buffer V_ { float v[]; };
layout(std430, binding = 3) readonly buffer Bias_ { float bias[]; };  // [heads, Tq, Tk]
layout(std430, binding = 4) writeonly buffer O_ { float o[]; };

layout(push_constant) uniform Push {
  uint Tq, Tk, dim;
  uint q_off, q_rs, q_bs;
  uint k_off, k_rs, k_bs;
  uint v_off, v_rs, v_bs;
  uint o_off, o_rs, o_bs;
  float scale;
  uint flags;  // 1: bias, 2: causal
}
p;

void main() {
  // The subgroup's own numbering, which subgroupShuffle addresses: Vulkan does not promise it
  // equals the local invocation ID, even when the workgroup is one full subgroup.
  const uint lane = gl_SubgroupInvocationID;
  const uint i0 = gl_WorkGroupID.x * TQ;
  const uint h = gl_WorkGroupID.y;
  const uint b = gl_WorkGroupID.z;
  const bool has_bias = (p.flags & 1u) != 0;
  const bool causal = (p.flags & 2u) != 0;
  const float NEG_INF = uintBitsToFloat(0xff800000u);
  const bool full_d = DL * SG == p.dim;

  float qv[TQ][DL], acc[TQ][DL], m[TQ], l[TQ];
  const uint qbase = p.q_off + b * p.q_bs + h * p.dim;
  for (uint r = 0; r < TQ; ++r) {
    const uint i = min(i0 + r, p.Tq - 1);  // rows past Tq repeat the last (not written)
    for (uint c = 0; c < DL; ++c) {
      const uint d = lane + SG * c;
      qv[r][c] = (full_d || d < p.dim) ? q[qbase + i * p.q_rs + d] * p.scale : 0.0;
      acc[r][c] = 0.0;
    }
    m[r] = -3.0e38;
    l[r] = 0.0;
  }

  const uint kend = causal ? min(p.Tk, i0 + TQ) : p.Tk;
  const uint kbase = p.k_off + b * p.k_bs + h * p.dim;
  const uint vbase = p.v_off + b * p.v_bs + h * p.dim;
  for (uint j0 = 0; j0 < kend; j0 += SG) {
    const uint jn = min(SG, kend - j0);
    float s[TQ];  // lane jj holds the score of key j0 + jj
    for (uint r = 0; r < TQ; ++r) s[r] = 0.0;
    [[unroll]] for (uint jj = 0; jj < SG; ++jj) {  // no break: unrolled (see top)
      float kv[DL];
      for (uint c = 0; c < DL; ++c) {
        const uint d = lane + SG * c;
        kv[c] = (jj < jn && (full_d || d < p.dim)) ? k[kbase + (j0 + jj) * p.k_rs + d] : 0.0;
      }
      for (uint r = 0; r < TQ; ++r) {
        float part = 0.0;
        for (uint c = 0; c < DL; ++c) part = fma(qv[r][c], kv[c], part);
        const float tot = subgroupAdd(part);
        if (lane == jj) s[r] = tot;
      }
    }
    float pr[TQ];
    const uint j = j0 + lane;
    for (uint r = 0; r < TQ; ++r) {
      const uint i = min(i0 + r, p.Tq - 1);
      float sc = s[r];
      const bool valid = lane < jn && (!causal || j <= i);
      if (valid && has_bias) sc += bias[(h * p.Tq + i) * p.Tk + j];
      if (!valid) sc = NEG_INF;
      const float mn = max(m[r], subgroupMax(sc));
      pr[r] = exp(sc - mn);
      const float alpha = exp(m[r] - mn);
      l[r] = l[r] * alpha + subgroupAdd(pr[r]);
      m[r] = mn;
      for (uint c = 0; c < DL; ++c) acc[r][c] *= alpha;
    }
    [[unroll]] for (uint jj = 0; jj < SG; ++jj) {
      float vv[DL];
      for (uint c = 0; c < DL; ++c) {
        const uint d = lane + SG * c;
        vv[c] = (jj < jn && (full_d || d < p.dim)) ? v[vbase + (j0 + jj) * p.v_rs + d] : 0.0;
      }
      for (uint r = 0; r < TQ; ++r) {
        const float pj = subgroupShuffle(pr[r], jj);
        for (uint c = 0; c < DL; ++c) acc[r][c] = fma(pj, vv[c], acc[r][c]);
      }
    }
  }

  const uint obase = p.o_off + b * p.o_bs + h * p.dim;
  for (uint r = 0; r < TQ; ++r) {
    const uint i = i0 + r;
    if (i >= p.Tq) break;
    const float inv = l[r] > 0.0 ? 1.0 / l[r] : 0.0;
    for (uint c = 0; c < DL; ++c) {
      const uint d = lane + SG * c;
      if (d < p.dim) o[obase + i * p.o_rs + d] = acc[r][c] * inv;
    }
  }
}
