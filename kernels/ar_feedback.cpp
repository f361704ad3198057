#include "kernels/ar_feedback.hpp"

#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "core/narrow.hpp"
#include "runtime/kernel.hpp"

namespace casg {
namespace {

struct Push {
  uint32_t mode, n, B, Dp, Dpred, Dm, A, S, Kp, H, Ta, t, W, flags, ta0, hop;
  float dt, alpha;
};

Push make_push(const ArDims& d, uint32_t mode, int64_t n, int64_t t, int64_t W, uint32_t flags,
               float alpha, int64_t hop = 0) {
  return Push{mode,
              to_u31(n, "ar_feedback: n"),
              to_u31(d.B, "ar_feedback: B"),
              to_u31(d.Dp, "ar_feedback: Dp"),
              to_u31(d.Dpred, "ar_feedback: Dpred"),
              to_u31(d.Dm(), "ar_feedback: Dm"),
              to_u31(d.A, "ar_feedback: A"),
              to_u31(d.S, "ar_feedback: S"),
              to_u31(d.Kp, "ar_feedback: Kp"),
              to_u31(d.H, "ar_feedback: H"),
              to_u31(d.Ta, "ar_feedback: Ta"),
              to_u31(t, "ar_feedback: t"),
              to_u31(W, "ar_feedback: W"),
              flags,
              to_u31(d.audio_base, "ar_feedback: audio_base"),
              to_u31(hop, "ar_feedback: hop"),
              d.dt,
              alpha};
}

// The encoder layout's first joint column: the root velocities before it are never refined.
constexpr uint32_t kJointColumns = 6;

// ---- CPU reference: the shader's arithmetic, element by element, in float. ----
struct Q {
  float w, x, y, z;
};
Q qmul(Q a, Q b) {
  return {
      a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
      a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}
void cross(const float* a, const float* b, float* o) {
  o[0] = a[1] * b[2] - a[2] * b[1];
  o[1] = a[2] * b[0] - a[0] * b[2];
  o[2] = a[0] * b[1] - a[1] * b[0];
}
void qrot(Q q, const float* v, float* o) {
  const float u[3] = {q.x, q.y, q.z};
  float t2[3], c[3];
  cross(u, v, t2);
  for (float& e : t2) e *= 2.0f;
  cross(u, t2, c);
  for (int k = 0; k < 3; ++k) o[k] = v[k] + q.w * t2[k] + c[k];
}
Q qnormalize(Q q) {
  const float s = 1.0f / std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
  return {q.w * s, q.x * s, q.y * s, q.z * s};
}
Q qexp(const float* w) {
  const float angle = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
  if (angle < 1e-12f) return qnormalize({1.0f, w[0] * 0.5f, w[1] * 0.5f, w[2] * 0.5f});
  const float s = std::sin(angle * 0.5f) / angle;
  return {std::cos(angle * 0.5f), w[0] * s, w[1] * s, w[2] * s};
}

struct CpuArgs {
  const Push& p;
  const float* src;
  const float* consts;
  const float* audio;
  const float* z;
  float* motion;
  float* poses;
  float* x_in;
  float* gru_in;

  float denorm_pred(uint32_t b, uint32_t i) const {
    const uint32_t os = 2 * p.Dp + p.Dpred, om = 2 * p.Dp;
    return src[b * p.Dpred + i] * consts[os + i] + consts[om + i];
  }
  void root_of(uint32_t b, float* pos, Q& q) const {
    if (p.t == 0) {
      pos[0] = pos[1] = pos[2] = 0.0f;
      q = {1, 0, 0, 0};
      return;
    }
    const float* prev = motion + size_t((p.t - 1) * p.B + b) * p.Dm;
    const Q pq{prev[p.Dpred], prev[p.Dpred + 1], prev[p.Dpred + 2], prev[p.Dpred + 3]};
    float v[3], w[3], r[3];
    for (uint32_t k = 0; k < 3; ++k) {
      v[k] = denorm_pred(b, 9 + k) * p.dt;
      w[k] = denorm_pred(b, 12 + k) * p.dt;
    }
    qrot(pq, v, r);
    for (int k = 0; k < 3; ++k) pos[k] = prev[k] + r[k];
    q = qnormalize(qmul(pq, qexp(w)));
  }
  float input_value(uint32_t b, uint32_t i, float pose, uint32_t frame) const {
    if (i < p.Dp) return pose;
    if (i < p.Dp + p.A)
      return audio[size_t(b * p.A + (i - p.Dp)) * p.Ta + std::min(frame - p.ta0, p.Ta - 1)];
    if (i < p.Dp + p.A + p.S) return z[b * p.S + (i - p.Dp - p.A)];
    return 0.0f;
  }
  void write_input(uint32_t b, uint32_t i, float v) const {
    x_in[b * p.Kp + i] = v;
    gru_in[size_t(b) * (p.H + p.Kp) + p.H + i] = v;
  }
  void run() const {
    const uint32_t in_mean = 0, in_std = p.Dp, len_at = 2 * p.Dp + 2 * p.Dpred;
    for (uint32_t idx = 0; idx < p.n; ++idx) {
      if (p.mode == 0) {
        const uint32_t N = std::max(p.Dm, p.Kp), b = idx / N, i = idx % N;
        const size_t row = size_t(p.t * p.B + b) * p.Dm;
        float pose = 0.0f;
        if (i < p.Dp) {
          pose = (denorm_pred(b, 9 + i) - consts[in_mean + i]) / consts[in_std + i];
          poses[size_t(p.t * p.B + b) * p.Dp + i] = pose;
        }
        if (i < p.Dm) {
          if (i < 9 || (i >= p.Dpred && i < p.Dpred + 4)) {
            float pos[3];
            Q q;
            root_of(b, pos, q);
            float v;
            if (i < 3) {
              v = pos[i];
            } else if (i < 9) {
              const float e[3] = {i < 6 ? 1.0f : 0.0f, i < 6 ? 0.0f : 1.0f, 0.0f};
              float axis[3];
              qrot(q, e, axis);
              v = axis[(i - 3) % 3];
            } else {
              const float qs[4] = {q.w, q.x, q.y, q.z};
              v = qs[i - p.Dpred];
            }
            motion[row + i] = v;
          } else if (i < p.Dpred) {
            motion[row + i] = denorm_pred(b, i);
          } else {
            motion[row + i] = 0.0f;
          }
        }
        if (i < p.Kp) write_input(b, i, input_value(b, i, pose, p.t + 1));
      } else if (p.mode == 1) {
        const uint32_t b = idx / p.Kp, i = idx % p.Kp;
        float pose = 0.0f;
        if (i < p.Dp)
          pose = (p.flags & 1) ? src[b * p.Dp + i] : poses[size_t((p.t - 1) * p.B + b) * p.Dp + i];
        write_input(b, i, input_value(b, i, pose, p.t));
      } else {
        const uint32_t i = idx % p.Dp, wb = idx / p.Dp, b = wb % p.B, w = wb / p.B;
        if (i < kJointColumns || consts[len_at + b] < float(p.t + p.W)) continue;
        const uint32_t f = p.t + w;
        const float pose = poses[size_t(f * p.B + b) * p.Dp + i];
        const float k = p.alpha * sem_crossfade(w, p.W, p.hop);
        motion[size_t(f * p.B + b) * p.Dm + 9 + i] +=
            k * (src[size_t(w * p.B + b) * p.Dp + i] - pose) * consts[in_std + i];
      }
    }
  }
};

void check_buffers(const ArDims& d, const ArBuffers& b) {
  expect_shape("ar_feedback", "consts", b.consts, {2 * d.Dp + 2 * d.Dpred + d.B});
  expect_shape("ar_feedback", "audio", b.audio, {d.B, d.A, d.Ta});
  expect_shape("ar_feedback", "z", b.z, {d.B, d.S});
  expect_shape("ar_feedback", "motion", b.motion, {d.T, d.B, d.Dm()});
  expect_shape("ar_feedback", "poses", b.poses, {d.T, d.B, d.Dp});
  expect_shape("ar_feedback", "x_in", b.x_in, {d.B, d.Kp});
  expect_shape("ar_feedback", "gru_in", b.gru_in, {d.B, d.H + d.Kp});
  check(d.Dpred >= 15 && d.Kp >= d.Dp + d.A + d.S, "ar_feedback: inconsistent sizes");
}

void run(Context& ctx, const Push& p, const Tensor& src, ArBuffers& b) {
  if (p.n == 0) return;
  if (ctx.is_cpu()) {
    CpuArgs{p,
            src.data(),
            b.consts.data(),
            b.audio.data(),
            b.z.data(),
            b.motion.data(),
            b.poses.data(),
            b.x_in.data(),
            b.gru_in.data()}
        .run();
    return;
  }
  const uint32_t groups = (p.n + 63) / 64;
  const uint32_t gx = std::min<uint32_t>(groups, 65535), gy = (groups + gx - 1) / gx;
  ctx.sequence().dispatch(
      ctx.device().kernel("ar_feedback"),
      {vk::in(src.buffer()), vk::in(b.consts.buffer()), vk::in(b.audio.buffer()),
       vk::in(b.z.buffer()), vk::inout(b.motion.buffer()), vk::inout(b.poses.buffer()),
       vk::out(b.x_in.buffer()), vk::out(b.gru_in.buffer())},
      p, {gx, gy, 1}, {double(p.n) * 10, double(p.n) * 16});
}

}  // namespace

void ar_step(Context& ctx, const ArDims& d, ArBuffers& b, const Tensor& pred, int64_t t) {
  check_buffers(d, b);
  expect_shape("ar_step", "prediction", pred, {d.B, d.Dpred});
  check(t >= 0 && t < d.T, "ar_step: frame out of range");
  const int64_t N = std::max(d.Dm(), d.Kp);
  run(ctx, make_push(d, 0, d.B * N, t, 0, 0, 0.0f), pred, b);
}

void ar_assemble(Context& ctx, const ArDims& d, ArBuffers& b, const Tensor* seed, int64_t t) {
  check_buffers(d, b);
  check(t >= 0 && t < d.T && (seed || t > 0), "ar_assemble: frame out of range");
  if (seed) expect_shape("ar_assemble", "seed", *seed, {d.B, d.Dp});
  run(ctx, make_push(d, 1, d.B * d.Kp, t, 0, seed ? 1u : 0u, 0.0f), seed ? *seed : b.poses, b);
}

float sem_crossfade(int64_t k, int64_t W, int64_t hop) {
  const int64_t o = W - hop;
  const auto rise = [&](int64_t j) {
    const double s = std::sin(3.14159265358979 * (double(j) + 0.5) / double(2 * o));
    return float(s * s);
  };
  if (k < o) return rise(k);
  if (k >= hop) return 1.0f - rise(k - hop);
  return 1.0f;
}

void ar_blend(Context& ctx, const ArDims& d, ArBuffers& b, const Tensor& decoded, int64_t t0,
              int64_t W, int64_t hop, float alpha) {
  check_buffers(d, b);
  check(t0 >= 0 && W >= 1 && t0 + W <= d.T, "ar_blend: window out of range");
  check(2 * hop >= W && hop <= W,
        "ar_blend: the hop must be between half the window and the window");
  expect_shape("ar_blend", "decoded", decoded, {W, d.B, d.Dp});
  run(ctx, make_push(d, 2, W * d.B * d.Dp, t0, W, 0, alpha, hop), decoded, b);
}

}  // namespace casg
