#version 450
// VQ training kernels (kernels/vq_train.hpp), atomic-free, chosen by p.mode:
//   0 stats:  workgroup (k, 64-column chunk): over rows [row0, row0 + rows), staged 64 indices
//             at a time in shared memory, sums[k, d] (+)= Σ_{idx_i = k} z[i, d] and, lane d = 0,
//             counts[k] (+)= #{idx_i = k}. Each code row is summed by its own workgroup.
//   1 grad:   dcodes[k, d] += coef (counts[k] codes[k, d] − sums[k, d])   (coef = w 2 / (N D))
//   2 st:     dz[i, d] = dzq[i, d] + coef (z[i, d] − e[idx_i, d]) (straight-through + commitment),
//             term[i, d] = (z − e)²
//   3 ema_n:  cluster_size[k] = decay cs + (1 − decay) counts[k]                 (lane per k)
//   4 ema_e:  embed_avg = decay ea + (1 − decay) sums; n = Σ cs (aux[0], by reduce.comp);
//             codes[k, d] = ea / ((cs_k + eps) / (n + K eps) n)   (Laplace smoothing)
//   5 refresh: codes_t[d, k] = codes[k, d], norms[k] = ‖codes[k]‖²                (lane per k)
//   6 reseed: dead pair j = (k, i): codes[k] = embed_avg[k] = z[i], cluster_size[k] = 1
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer Z_ { float z[]; };
layout(std430, binding = 1) readonly buffer I_ { float idx[]; };
layout(std430, binding = 2) readonly buffer DZQ_ { float dzq[]; };
layout(std430, binding = 3) buffer C_ { float codes[]; };
layout(std430, binding = 4) buffer CT_ { float codes_t[]; };
layout(std430, binding = 5) buffer NM_ { float norms[]; };
layout(std430, binding = 6) buffer CNT_ { float counts[]; };
layout(std430, binding = 7) buffer SUM_ { float sums[]; };
layout(std430, binding = 8) buffer CS_ { float cs[]; };
layout(std430, binding = 9) buffer EA_ { float ea[]; };
layout(std430, binding = 10) buffer OUT_ { float outv[]; };
layout(std430, binding = 11) writeonly buffer TERM_ { float term[]; };
layout(std430, binding = 12) readonly buffer AUX_ { float aux[]; };  // mode 4: Σ cs; mode 6: pairs

layout(push_constant) uniform Push {
  uint N, K, D, mode, row0, rows, accumulate, ndead;
  float coef, decay, eps;
}
p;

shared float staged[64];

uint lane_index() { return gl_GlobalInvocationID.x + gl_WorkGroupID.y * gl_NumWorkGroups.x * 64u; }

void main() {
  const uint l = gl_LocalInvocationID.x;
  if (p.mode == 0u) {
    const uint k = gl_WorkGroupID.y, d = gl_WorkGroupID.x * 64u + l;
    float s = 0.0, c = 0.0;
    for (uint r0 = 0u; r0 < p.rows; r0 += 64u) {
      barrier();
      staged[l] = r0 + l < p.rows ? idx[p.row0 + r0 + l] : -1.0;
      barrier();
      const uint m = min(64u, p.rows - r0);
      for (uint t = 0u; t < m; ++t)
        if (staged[t] >= 0.0 && uint(staged[t]) == k) {
          c += 1.0;
          if (d < p.D) s += z[(p.row0 + r0 + t) * p.D + d];
        }
    }
    if (d < p.D) sums[k * p.D + d] = p.accumulate != 0u ? sums[k * p.D + d] + s : s;
    if (l == 0u) counts[k] = p.accumulate != 0u ? counts[k] + c : c;
    return;
  }
  const uint e = lane_index();
  if (p.mode == 1u) {
    if (e >= p.K * p.D) return;
    const uint k = e / p.D;
    outv[e] += p.coef * (counts[k] * codes[e] - sums[e]);
  } else if (p.mode == 2u) {
    if (e >= p.N * p.D) return;
    const uint i = e / p.D, d = e % p.D;
    const float diff = z[e] - codes[uint(idx[i]) * p.D + d];
    outv[e] = dzq[e] + p.coef * diff;
    term[e] = diff * diff;
  } else if (p.mode == 3u) {
    if (e >= p.K) return;
    cs[e] = p.decay * cs[e] + (1.0 - p.decay) * counts[e];
  } else if (p.mode == 4u) {
    if (e >= p.K * p.D) return;
    const uint k = e / p.D, d = e % p.D;
    const float n = aux[0];
    const float a = p.decay * ea[e] + (1.0 - p.decay) * sums[e];
    ea[e] = a;
    codes[e] = a / ((cs[k] + p.eps) / (n + float(p.K) * p.eps) * n);
  } else if (p.mode == 5u) {
    if (e >= p.K) return;
    float s = 0.0;
    for (uint d = 0u; d < p.D; ++d) {
      const float c = codes[e * p.D + d];
      codes_t[d * p.K + e] = c;
      s += c * c;
    }
    norms[e] = s;
  } else if (p.mode == 6u) {
    if (e >= p.ndead * p.D) return;
    const uint j = e / p.D, d = e % p.D;
    const uint k = uint(aux[2u * j]), i = uint(aux[2u * j + 1u]);
    const float v = z[i * p.D + d];
    codes[k * p.D + d] = v;
    ea[k * p.D + d] = v;
    if (d == 0u) cs[k] = 1.0;
  }
}
