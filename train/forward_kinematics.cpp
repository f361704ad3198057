#include "train/forward_kinematics.hpp"

#include <cmath>

#include "core/error.hpp"
#include "core/narrow.hpp"
#include "kernels/parallel.hpp"
#include "runtime/kernel.hpp"

namespace casg::train {
namespace {

struct FkPush {
  uint32_t N, C, J, positions, rotations, velocities, angular_velocities, mode;
};

// The shader's push constants for N rows: mode 0 the forward, 1 the backward.
FkPush fk_push(const ForwardKinematics& k, int64_t N, uint32_t mode) {
  const motion::FeatureLayout& l = k.layout;
  return {to_u32(N, "forward_kinematics: N"),
          to_u32(l.dims, "forward_kinematics: C"),
          to_u32(l.joints, "forward_kinematics: J"),
          to_u32(l.positions, "forward_kinematics: positions"),
          to_u32(l.rotations, "forward_kinematics: rotations"),
          to_u32(l.velocities, "forward_kinematics: velocities"),
          to_u32(l.angular_velocities, "forward_kinematics: angular_velocities"),
          mode};
}

// The CPU reference, in float like the shader. Vectors are float[3], matrices float[9] row-major.
using V3 = float[3];

void cross(const float* a, const float* b, float* out) {
  const float x = a[1] * b[2] - a[2] * b[1], y = a[2] * b[0] - a[0] * b[2],
              z = a[0] * b[1] - a[1] * b[0];
  out[0] = x, out[1] = y, out[2] = z;
}
float norm(const float* a) { return std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }
void mat_vec(const float* m, const float* v, float* out) {  // out = m v
  for (int r = 0; r < 3; ++r) out[r] = m[3 * r] * v[0] + m[3 * r + 1] * v[1] + m[3 * r + 2] * v[2];
}
void mat_t_vec(const float* m, const float* v, float* out) {  // out = mᵀ v
  for (int c = 0; c < 3; ++c) out[c] = m[c] * v[0] + m[3 + c] * v[1] + m[6 + c] * v[2];
}

constexpr float kEps = 1e-10f;

// The 2-axis form [a, b] -> L = [x̂ ŷ ẑ] (columns), z = a × b, y = z × a.
void orthonormalise(const float* ab, float* L) {
  V3 z, y;
  cross(ab, ab + 3, z);
  cross(z, ab, y);
  const float na = norm(ab) + kEps, ny = norm(y) + kEps, nz = norm(z) + kEps;
  for (int r = 0; r < 3; ++r)
    L[3 * r] = ab[r] / na, L[3 * r + 1] = y[r] / ny, L[3 * r + 2] = z[r] / nz;
}

// g += d(v / (‖v‖ + eps)) / dv applied to gn.
void normalise_backward(const float* v, const float* gn, float* g) {
  const float n = norm(v), s = n + kEps;
  const float vg = v[0] * gn[0] + v[1] * gn[1] + v[2] * gn[2];
  const float k = n > 0.0f ? vg / (n * s * s) : 0.0f;
  for (int r = 0; r < 3; ++r) g[r] += gn[r] / s - v[r] * k;
}

// gL (row-major, the gradient w.r.t. L) -> gab, the gradient w.r.t. the 2-axis form.
void orthonormalise_backward(const float* ab, const float* gL, float* gab) {
  V3 z, y, gx, gy, gz, ga{0, 0, 0}, gyv{0, 0, 0}, gzv{0, 0, 0}, t;
  cross(ab, ab + 3, z);
  cross(z, ab, y);
  for (int r = 0; r < 3; ++r) gx[r] = gL[3 * r], gy[r] = gL[3 * r + 1], gz[r] = gL[3 * r + 2];
  normalise_backward(ab, gx, ga);
  normalise_backward(y, gy, gyv);
  normalise_backward(z, gz, gzv);
  cross(ab, gyv, t);  // y = z × a: dz += a × gy, da += gy × z
  for (int r = 0; r < 3; ++r) gzv[r] += t[r];
  cross(gyv, z, t);
  for (int r = 0; r < 3; ++r) ga[r] += t[r];
  cross(ab + 3, gzv, t);  // z = a × b: da += b × gz, db += gz × a
  for (int r = 0; r < 3; ++r) gab[r] = ga[r] + t[r];
  cross(gzv, ab, gab + 3);
}

void forward_row(const ForwardKinematics& k, const float* in, float* out) {
  const motion::FeatureLayout& l = k.layout;
  for (int i = 0; i < l.joints; ++i) {
    float* o = out + kFkWidth * i;
    float L[9];
    orthonormalise(in + l.rotation(i), L);
    const float* lp = in + l.position(i);
    const float* lw = in + l.angular_velocity(i);
    const float* lv = in + l.velocity(i);
    const int p = k.parents[size_t(i)];
    if (p < 0) {
      for (int e = 0; e < 9; ++e) o[kFkRotation + e] = L[e];
      for (int r = 0; r < 3; ++r)
        o[kFkPosition + r] = lp[r], o[kFkAngularVelocity + r] = lw[r], o[kFkVelocity + r] = lv[r];
      continue;
    }
    const float* q = out + kFkWidth * p;
    const float* Rp = q + kFkRotation;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c)
        o[kFkRotation + 3 * r + c] =
            Rp[3 * r] * L[c] + Rp[3 * r + 1] * L[3 + c] + Rp[3 * r + 2] * L[6 + c];
    V3 u, rw, rv, wu;
    mat_vec(Rp, lp, u);
    mat_vec(Rp, lw, rw);
    mat_vec(Rp, lv, rv);
    cross(q + kFkAngularVelocity, u, wu);
    for (int r = 0; r < 3; ++r) {
      o[kFkPosition + r] = q[kFkPosition + r] + u[r];
      o[kFkAngularVelocity + r] = q[kFkAngularVelocity + r] + rw[r];
      o[kFkVelocity + r] = q[kFkVelocity + r] + rv[r] + wu[r];
    }
  }
}

// Reverse mode over the joints, children before parents: adj starts as dfk and gathers each
// joint's full gradient before the joint is visited.
void backward_row(const ForwardKinematics& k, const float* in, const float* fk, float* adj,
                  float* din) {
  const motion::FeatureLayout& l = k.layout;
  for (int i = l.joints - 1; i >= 0; --i) {
    const float* a = adj + kFkWidth * i;
    const float* gR = a + kFkRotation;
    const float* gx = a + kFkPosition;
    const float* gw = a + kFkAngularVelocity;
    const float* gv = a + kFkVelocity;
    float* dlp = din + l.position(i);
    float* dlw = din + l.angular_velocity(i);
    float* dlv = din + l.velocity(i);
    float gL[9], gab[6];
    const int p = k.parents[size_t(i)];
    if (p < 0) {
      for (int e = 0; e < 9; ++e) gL[e] = gR[e];
      for (int r = 0; r < 3; ++r) dlp[r] += gx[r], dlw[r] += gw[r], dlv[r] += gv[r];
    } else {
      const float* q = fk + kFkWidth * p;
      const float* Rp = q + kFkRotation;
      const float* lp = in + l.position(i);
      const float* lw = in + l.angular_velocity(i);
      const float* lv = in + l.velocity(i);
      float L[9];
      orthonormalise(in + l.rotation(i), L);
      float* ap = adj + kFkWidth * p;
      V3 u, t, gu;
      mat_vec(Rp, lp, u);
      cross(gv, q + kFkAngularVelocity, gu);  // v_i's w_p × u: du = gv × w_p, dw_p = u × gv
      for (int r = 0; r < 3; ++r) gu[r] += gx[r];
      cross(u, gv, t);
      for (int r = 0; r < 3; ++r) {
        ap[kFkPosition + r] += gx[r];
        ap[kFkAngularVelocity + r] += gw[r] + t[r];
        ap[kFkVelocity + r] += gv[r];
      }
      // R_p enters through R_p L, R_p l, R_p ω and R_p u.
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c)
          ap[kFkRotation + 3 * r + c] += gR[3 * r] * L[3 * c] + gR[3 * r + 1] * L[3 * c + 1] +
                                         gR[3 * r + 2] * L[3 * c + 2] + gu[r] * lp[c] +
                                         gw[r] * lw[c] + gv[r] * lv[c];
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c)
          gL[3 * r + c] = Rp[r] * gR[c] + Rp[3 + r] * gR[3 + c] + Rp[6 + r] * gR[6 + c];
      mat_t_vec(Rp, gu, t);
      for (int r = 0; r < 3; ++r) dlp[r] += t[r];
      mat_t_vec(Rp, gw, t);
      for (int r = 0; r < 3; ++r) dlw[r] += t[r];
      mat_t_vec(Rp, gv, t);
      for (int r = 0; r < 3; ++r) dlv[r] += t[r];
    }
    orthonormalise_backward(in + l.rotation(i), gL, gab);
    float* drot = din + l.rotation(i);
    for (int e = 0; e < 6; ++e) drot[e] += gab[e];
  }
}

void check_pred(const char* op, const ForwardKinematics& k, const Tensor& pred) {
  check(pred.rank() >= 2 && pred.dim(-1) == k.layout.dims,
        std::string(op) + ": pred has shape " + shape_str(pred.shape()) + ", expected [..., " +
            std::to_string(k.layout.dims) + "]");
}

}  // namespace

ForwardKinematics make_forward_kinematics(Context& ctx, const motion::FeatureLayout& layout,
                                          const std::vector<int>& parents) {
  check(int64_t(parents.size()) == layout.joints && !parents.empty() && parents[0] < 0,
        "forward_kinematics: " + std::to_string(parents.size()) + " parents for " +
            std::to_string(layout.joints) + " joints, or joint 0 has a parent");
  std::vector<float> pf(parents.size());
  for (size_t i = 0; i < parents.size(); ++i) {
    check(i == 0 || (parents[i] >= 0 && size_t(parents[i]) < i),
          "forward_kinematics: joint " + std::to_string(i) + "'s parent does not come before it");
    pf[i] = float(i == 0 ? -1 : parents[i]);
  }
  return {layout, parents, ctx.from({int64_t(pf.size())}, pf)};
}

void forward_kinematics(Context& ctx, const ForwardKinematics& k, const Tensor& pred, Tensor& fk) {
  check_pred("forward_kinematics", k, pred);
  const int64_t C = k.layout.dims, N = pred.numel() / C, J = k.layout.joints;
  expect_shape("forward_kinematics", "fk", fk, {N, J, kFkWidth});
  if (N == 0) return;
  if (ctx.is_cpu()) {
    parallel_blocks(N, [&](int64_t begin, int64_t end) {
      for (int64_t n = begin; n < end; ++n)
        forward_row(k, pred.data() + n * C, fk.data() + n * J * kFkWidth);
    });
    return;
  }
  const FkPush push = fk_push(k, N, 0);
  const vk::Buffer& dummy = ctx.dummy();
  ctx.sequence().dispatch(
      ctx.device().kernel("forward_kinematics"),
      {vk::in(pred.buffer()), vk::in(k.parents_t.buffer()), vk::inout(fk.buffer()),
       vk::unused(dummy), vk::unused(dummy), vk::unused(dummy)},
      push, {to_u32((N + 63) / 64, "forward_kinematics: workgroups"), 1, 1},
      {120.0 * N * J, 4.0 * N * (C + J * kFkWidth)});
}

void forward_kinematics_backward(Context& ctx, const ForwardKinematics& k, const Tensor& pred,
                                 const Tensor& fk, const Tensor& dfk, Tensor& dpred) {
  check_pred("forward_kinematics_backward", k, pred);
  const int64_t C = k.layout.dims, N = pred.numel() / C, J = k.layout.joints;
  expect_shape("forward_kinematics_backward", "fk", fk, {N, J, kFkWidth});
  expect_shape("forward_kinematics_backward", "dfk", dfk, {N, J, kFkWidth});
  expect_shape("forward_kinematics_backward", "dpred", dpred, pred.shape());
  if (N == 0) return;
  if (ctx.is_cpu()) {
    parallel_blocks(N, [&](int64_t begin, int64_t end) {
      std::vector<float> adj(size_t(J * kFkWidth));
      for (int64_t n = begin; n < end; ++n) {
        const float* d = dfk.data() + n * J * kFkWidth;
        adj.assign(d, d + J * kFkWidth);
        backward_row(k, pred.data() + n * C, fk.data() + n * J * kFkWidth, adj.data(),
                     dpred.data() + n * C);
      }
    });
    return;
  }
  // The shader's adjoint workspace, one [J, 18] block a row, seeded from dfk by the shader.
  Tensor adj = ctx.zeros(dfk.shape());
  const FkPush push = fk_push(k, N, 1);
  ctx.sequence().dispatch(
      ctx.device().kernel("forward_kinematics"),
      {vk::in(pred.buffer()), vk::in(k.parents_t.buffer()), vk::mode_read(fk.buffer()),
       vk::in(dfk.buffer()), vk::inout(adj.buffer()), vk::inout(dpred.buffer())},
      push, {to_u32((N + 63) / 64, "forward_kinematics: workgroups"), 1, 1},
      {200.0 * N * J, 4.0 * N * (2 * C + 3 * J * kFkWidth)});
}

}  // namespace casg::train
