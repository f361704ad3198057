#version 450
// token_sample (kernels/token_sample.hpp), one workgroup per item b, lane j over chunk j of the
// codes (kTokenChunks = 64 contiguous chunks). The lanes find their chunk's first largest logit
// (lane 0 combines the chunks in order) and, when a top k applies, the code of rank k − 1
// (logit descending, index ascending; find_kth). At temperature T > 0 with k > 1 each lane sums
// its chunk's weights exp((l − max) / T) (0 outside the top k) in index order, and lane 0 draws:
// the chunk sums in chunk order, u · total, the first chunk whose running sum passes it, the
// first code within it that does. The CPU reference does the same float operations. Then every
// lane copies part of the chosen code's row of the table.
#extension GL_GOOGLE_include_directive : require
#include "philox.glsl"
layout(local_size_x = 64) in;

layout(std430, binding = 0) readonly buffer Logits_ { float logits[]; };
layout(std430, binding = 1) readonly buffer Keys_ { uvec4 keys[]; };
layout(std430, binding = 2) readonly buffer Table_ { float table[]; };
layout(std430, binding = 3) writeonly buffer Indices_ { float indices[]; };
layout(std430, binding = 4) writeonly buffer Rows_ { float rows[]; };

layout(push_constant) uniform Push {
  uint B, N, D, frame;
  float temperature;
  uint top_k, purpose;
}
p;

const uint kChunks = 64u;
const uint kNone = 0xFFFFFFFFu;

shared float chunk_max[kChunks];
shared uint chunk_best[kChunks];
shared float chunk_sum[kChunks];
shared uint best_code, kth, chosen;
// Radix select, 4 bits a round: round r's histogram of its digit, so no round resets one.
shared uint digit_count[8][16];
shared uint chunk_ties[kChunks];

// An order-preserving key of a logit: larger logit, larger key (−0 as +0, as == sees them).
uint order_key(float l) {
  const uint bits = l == 0.0 ? 0u : floatBitsToUint(l);
  return (bits & 0x80000000u) != 0u ? ~bits : bits | 0x80000000u;
}

// kth = the code of rank top_k − 1 (logit descending, index ascending), found without sorting:
// a radix select of the k-th largest key in 8 rounds of 4 bits from the top (the lanes count
// their chunk's codes that match the prefix by the round's digit, by integer atomics: the same
// counts in any order; every lane then takes the same step), then the r-th code of that key in
// index order, r the place among the codes of that key that the select left.
void find_kth(uint base, uint lane, uint lo, uint hi, uint c) {
  for (uint i = lane; i < 8u * 16u; i += kChunks) digit_count[i / 16u][i % 16u] = 0u;
  memoryBarrierShared();
  barrier();
  uint prefix = 0u, mask = 0u, remaining = p.top_k;
  for (uint round = 0u; round < 8u; ++round) {
    const uint shift = 28u - 4u * round;
    for (uint i = lo; i < hi; ++i) {
      const uint key = order_key(logits[base + i]);
      if ((key & mask) == prefix) atomicAdd(digit_count[round][(key >> shift) & 15u], 1u);
    }
    memoryBarrierShared();
    barrier();
    for (int digit = 15; digit >= 0; --digit) {
      const uint above = digit_count[round][digit];
      if (above >= remaining) {
        prefix |= uint(digit) << shift;
        break;
      }
      remaining -= above;
    }
    mask |= 15u << shift;
  }
  uint ties = 0u;
  for (uint i = lo; i < hi; ++i) ties += order_key(logits[base + i]) == prefix ? 1u : 0u;
  chunk_ties[lane] = ties;
  memoryBarrierShared();
  barrier();
  if (lane != 0u) return;
  uint j = 0u;
  for (; j + 1u < kChunks && chunk_ties[j] < remaining; ++j) remaining -= chunk_ties[j];
  for (uint i = min(p.N, j * c); i < min(p.N, (j + 1u) * c); ++i)
    if (order_key(logits[base + i]) == prefix && --remaining == 0u) kth = i;
}

// Code i's weight among the top k (kth == kNone: every code), from the largest logit m.
float weight(uint base, uint i, float m) {
  const float l = logits[base + i];
  if (kth != kNone) {
    const float lk = logits[base + kth];
    if (!(l > lk || (l == lk && i <= kth))) return 0.0;
  }
  return exp((l - m) / p.temperature);
}

// Lane 0's draw with the uniform u (kernels/token_sample.cpp's draw_code).
uint draw(uint base, uint c, float m, float u) {
  float total = 0.0;
  for (uint j = 0u; j < kChunks; ++j) total += chunk_sum[j];
  const float target = u * total;
  float running = 0.0;
  for (uint j = 0u; j < kChunks; ++j) {
    if (!(running + chunk_sum[j] > target)) {
      running += chunk_sum[j];
      continue;
    }
    uint last = kNone;
    for (uint i = min(p.N, j * c); i < min(p.N, (j + 1u) * c); ++i) {
      const float w = weight(base, i, m);
      running += w;
      if (running > target) return i;
      if (w > 0.0) last = i;
    }
    return last;
  }
  for (uint i = p.N - 1u; i > 0u; --i)
    if (weight(base, i, m) > 0.0) return i;
  return 0u;
}

void main() {
  const uint b = gl_WorkGroupID.x + gl_WorkGroupID.y * gl_NumWorkGroups.x;
  if (b >= p.B) return;  // the whole workgroup: the barriers below stay uniform
  const uint lane = gl_LocalInvocationID.x, base = b * p.N;
  const uint c = (p.N + kChunks - 1u) / kChunks;
  const uint lo = min(p.N, lane * c), hi = min(p.N, lo + c);
  const bool sampling = p.temperature != 0.0 && p.top_k > 1u;

  float m = 0.0;
  uint best = kNone;
  for (uint i = lo; i < hi; ++i)
    if (best == kNone || logits[base + i] > m) m = logits[base + i], best = i;
  chunk_max[lane] = m;
  chunk_best[lane] = best;
  if (lane == 0u) kth = kNone;
  memoryBarrierShared();
  barrier();
  if (sampling && p.top_k < p.N) find_kth(base, lane, lo, hi, c);
  if (lane == 0u) {
    uint first = kNone;
    float fm = 0.0;
    for (uint j = 0u; j < kChunks; ++j)
      if (chunk_best[j] != kNone && (first == kNone || chunk_max[j] > fm))
        fm = chunk_max[j], first = chunk_best[j];
    best_code = first;
  }
  memoryBarrierShared();
  barrier();
  if (sampling) {
    const float top = logits[base + best_code];
    float s = 0.0;
    for (uint i = lo; i < hi; ++i) s += weight(base, i, top);
    chunk_sum[lane] = s;
    memoryBarrierShared();
    barrier();
    if (lane == 0u) {
      const float u = philox_uniform(philox_draw(keys[b], p.frame, 0u, p.purpose).x);
      chosen = draw(base, c, top, u);
    }
  } else if (lane == 0u) {
    chosen = best_code;
  }
  memoryBarrierShared();
  barrier();
  const uint code = chosen;
  if (lane == 0u) indices[b] = float(code);
  for (uint d = lane; d < p.D; d += kChunks) rows[b * p.D + d] = table[code * p.D + d];
}
