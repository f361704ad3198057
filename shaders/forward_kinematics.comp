#version 450
// Forward kinematics with velocities and its backward (train/forward_kinematics.hpp), one lane
// per row of pred [N, C] walking the J joints (parents come first). fk is [N, J, 18] per joint:
// R row-major (9) | position | angular velocity | velocity.
//   mode 0: forward -> fk (the lane reads back its own parents' entries)
//   mode 1: backward from fk and dfk: adj (a workspace, seeded with dfk) gathers each joint's
//           gradient, children first; dpred += at the joint columns
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer Pred_ { float pred[]; };
layout(std430, binding = 1) readonly buffer Parents_ { float parents[]; };
layout(std430, binding = 2) buffer Fk_ { float fk[]; };
layout(std430, binding = 3) readonly buffer DFk_ { float dfk[]; };
layout(std430, binding = 4) buffer Adj_ { float adj[]; };
layout(std430, binding = 5) buffer DPred_ { float dpred[]; };

layout(push_constant) uniform Push {
  uint N, C, J, positions, rotations, velocities, angular_velocities, mode;
}
p;

const uint W = 18u;
const uint ROT = 0u, POS = 9u, ANG = 12u, VEL = 15u;
const float EPS = 1e-10;

vec3 pred3(uint at) { return vec3(pred[at], pred[at + 1u], pred[at + 2u]); }
vec3 fk3(uint at) { return vec3(fk[at], fk[at + 1u], fk[at + 2u]); }
vec3 adj3(uint at) { return vec3(adj[at], adj[at + 1u], adj[at + 2u]); }
// Row-major storage; GLSL matrices are column-major, so load and store transpose.
mat3 fk_mat(uint at) {
  return transpose(mat3(fk[at], fk[at + 1u], fk[at + 2u], fk[at + 3u], fk[at + 4u], fk[at + 5u],
                        fk[at + 6u], fk[at + 7u], fk[at + 8u]));
}
mat3 adj_mat(uint at) {
  return transpose(mat3(adj[at], adj[at + 1u], adj[at + 2u], adj[at + 3u], adj[at + 4u],
                        adj[at + 5u], adj[at + 6u], adj[at + 7u], adj[at + 8u]));
}
void put_fk3(uint at, vec3 v) {
  fk[at] = v.x;
  fk[at + 1u] = v.y;
  fk[at + 2u] = v.z;
}
void add_adj3(uint at, vec3 v) {
  adj[at] += v.x;
  adj[at + 1u] += v.y;
  adj[at + 2u] += v.z;
}
void add_dpred3(uint at, vec3 v) {
  dpred[at] += v.x;
  dpred[at + 1u] += v.y;
  dpred[at + 2u] += v.z;
}

// The 2-axis form [a, b] -> [x̂ ŷ ẑ] (columns), z = a × b, y = z × a (xform_orthogonalize_from_xy).
mat3 orthonormalise(vec3 a, vec3 b) {
  const vec3 z = cross(a, b), y = cross(z, a);
  return mat3(a / (length(a) + EPS), y / (length(y) + EPS), z / (length(z) + EPS));
}

vec3 normalise_backward(vec3 v, vec3 gn) {
  const float n = length(v), s = n + EPS;
  const float k = n > 0.0 ? dot(v, gn) / (n * s * s) : 0.0;
  return gn / s - v * k;
}

void main() {
  const uint row = gl_GlobalInvocationID.x;
  if (row >= p.N) return;
  const uint in0 = row * p.C, out0 = row * p.J * W;
  if (p.mode == 0u) {
    for (uint i = 0u; i < p.J; ++i) {
      const uint o = out0 + i * W;
      const mat3 L =
          orthonormalise(pred3(in0 + p.rotations + 6u * i), pred3(in0 + p.rotations + 6u * i + 3u));
      const vec3 lp = pred3(in0 + p.positions + 3u * i);
      const vec3 lw = pred3(in0 + p.angular_velocities + 3u * i);
      const vec3 lv = pred3(in0 + p.velocities + 3u * i);
      mat3 R = L;
      vec3 x = lp, w = lw, v = lv;
      const float pf = parents[i];
      if (pf >= 0.0) {
        const uint q = out0 + uint(pf) * W;
        const mat3 Rp = fk_mat(q + ROT);
        const vec3 u = Rp * lp;
        R = Rp * L;
        x = fk3(q + POS) + u;
        w = fk3(q + ANG) + Rp * lw;
        v = fk3(q + VEL) + Rp * lv + cross(fk3(q + ANG), u);
      }
      const mat3 Rt = transpose(R);
      for (uint e = 0u; e < 3u; ++e) put_fk3(o + ROT + 3u * e, Rt[e]);
      put_fk3(o + POS, x);
      put_fk3(o + ANG, w);
      put_fk3(o + VEL, v);
    }
    return;
  }
  for (uint e = 0u; e < p.J * W; ++e) adj[out0 + e] = dfk[out0 + e];
  for (uint k = p.J; k > 0u; --k) {
    const uint i = k - 1u, a = out0 + i * W;
    const uint ra = in0 + p.rotations + 6u * i;
    const vec3 ab_a = pred3(ra), ab_b = pred3(ra + 3u);
    const mat3 gR = adj_mat(a + ROT);
    const vec3 gx = adj3(a + POS), gw = adj3(a + ANG), gv = adj3(a + VEL);
    mat3 gL = gR;
    const float pf = parents[i];
    if (pf < 0.0) {
      add_dpred3(in0 + p.positions + 3u * i, gx);
      add_dpred3(in0 + p.angular_velocities + 3u * i, gw);
      add_dpred3(in0 + p.velocities + 3u * i, gv);
    } else {
      const uint q = out0 + uint(pf) * W;
      const mat3 Rp = fk_mat(q + ROT);
      const mat3 L = orthonormalise(ab_a, ab_b);
      const vec3 lp = pred3(in0 + p.positions + 3u * i);
      const vec3 lw = pred3(in0 + p.angular_velocities + 3u * i);
      const vec3 lv = pred3(in0 + p.velocities + 3u * i);
      const vec3 u = Rp * lp;
      const vec3 gu = gx + cross(gv, fk3(q + ANG));  // v_i's w_p × u
      add_adj3(q + POS, gx);
      add_adj3(q + ANG, gw + cross(u, gv));
      add_adj3(q + VEL, gv);
      // R_p enters through R_p L, R_p l, R_p ω and R_p u: outer products (column-major: m[c][r]).
      const mat3 gRp =
          gR * transpose(L) + outerProduct(gu, lp) + outerProduct(gw, lw) + outerProduct(gv, lv);
      const mat3 gRpt = transpose(gRp);
      for (uint e = 0u; e < 3u; ++e) add_adj3(q + ROT + 3u * e, gRpt[e]);
      gL = transpose(Rp) * gR;
      add_dpred3(in0 + p.positions + 3u * i, transpose(Rp) * gu);
      add_dpred3(in0 + p.angular_velocities + 3u * i, transpose(Rp) * gw);
      add_dpred3(in0 + p.velocities + 3u * i, transpose(Rp) * gv);
    }
    // Through the orthonormalisation back to the 2-axis form.
    const vec3 z = cross(ab_a, ab_b), y = cross(z, ab_a);
    vec3 ga = normalise_backward(ab_a, gL[0]);
    const vec3 gy = normalise_backward(y, gL[1]);
    vec3 gz = normalise_backward(z, gL[2]) + cross(ab_a, gy);
    ga += cross(gy, z) + cross(ab_b, gz);
    add_dpred3(ra, ga);
    add_dpred3(ra + 3u, cross(gz, ab_a));
  }
}
