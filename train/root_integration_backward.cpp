#include "train/root_integration_backward.hpp"

#include <cmath>

#include "core/error.hpp"
#include "core/narrow.hpp"
#include "runtime/kernel.hpp"

namespace casg::train {
namespace {

struct RootPush {
  uint32_t T, B, C, v_col, w_col, mode, flags;
  float dt;
};

void check_pred(const char* op, const Tensor& pred, int64_t v_col, int64_t w_col) {
  check(pred.rank() == 3 && pred.dim(0) >= 1,
        std::string(op) + ": pred has shape " + shape_str(pred.shape()) + ", expected [T, B, C]");
  check(v_col >= 0 && v_col + 3 <= pred.dim(2) && w_col >= 0 && w_col + 3 <= pred.dim(2),
        std::string(op) + ": velocity columns outside pred's " + std::to_string(pred.dim(2)));
}

}  // namespace

void root_integrate(Context& ctx, const Tensor& pred, int64_t v_col, int64_t w_col, float dt,
                    Tensor& pos, Tensor& rot6) {
  check_pred("root_integrate", pred, v_col, w_col);
  const int64_t T = pred.dim(0), B = pred.dim(1), C = pred.dim(2);
  expect_shape("root_integrate", "pos", pos, {T, B, 3});
  expect_shape("root_integrate", "rot6", rot6, {T, B, 6});
  if (B == 0) return;
  if (ctx.is_cpu()) {
    const float* P = pred.data();
    for (int64_t b = 0; b < B; ++b) {
      float x[3] = {0, 0, 0}, th = 0;
      for (int64_t t = 0; t < T; ++t) {
        const float* r = P + (t * B + b) * C;
        if (t > 0) {
          const float vx = r[v_col] * dt, vy = r[v_col + 1] * dt, vz = r[v_col + 2] * dt;
          const float c = std::cos(th), s = std::sin(th);
          x[0] += c * vx + s * vz;
          x[1] += vy;
          x[2] += -s * vx + c * vz;
          th += r[w_col + 1] * dt;
        }
        const int64_t o = t * B + b;
        for (int k = 0; k < 3; ++k) pos.data()[3 * o + k] = x[k];
        const float c = std::cos(th), s = std::sin(th);
        const float six[6] = {c, 0, -s, 0, 1, 0};
        for (int k = 0; k < 6; ++k) rot6.data()[6 * o + k] = six[k];
      }
    }
    return;
  }
  RootPush push{to_u32(T, "root_integrate: T"),
                to_u32(B, "root_integrate: B"),
                to_u32(C, "root_integrate: C"),
                to_u32(v_col, "root_integrate: v_col"),
                to_u32(w_col, "root_integrate: w_col"),
                0,
                0,
                dt};
  const vk::Buffer& dummy = ctx.dummy();
  ctx.sequence().dispatch(ctx.device().kernel("root_integration"),
                          {vk::in(pred.buffer()), vk::out(pos.buffer()), vk::out(rot6.buffer()),
                           vk::unused(dummy), vk::unused(dummy), vk::unused(dummy)},
                          push, {to_u32((B + 63) / 64, "root_integrate: workgroups"), 1, 1},
                          {20.0 * T * B, 4.0 * T * B * 15});
}

void root_integrate_backward(Context& ctx, const Tensor& pred, int64_t v_col, int64_t w_col,
                             float dt, const Tensor& rot6, const Tensor* dpos, const Tensor* drot6,
                             Tensor& dpred) {
  check_pred("root_integrate_backward", pred, v_col, w_col);
  const int64_t T = pred.dim(0), B = pred.dim(1), C = pred.dim(2);
  expect_shape("root_integrate_backward", "rot6", rot6, {T, B, 6});
  if (dpos) expect_shape("root_integrate_backward", "dpos", *dpos, {T, B, 3});
  if (drot6) expect_shape("root_integrate_backward", "drot6", *drot6, {T, B, 6});
  expect_shape("root_integrate_backward", "dpred", dpred, pred.shape());
  if (B == 0 || T < 2 || (!dpos && !drot6)) return;
  if (ctx.is_cpu()) {
    const float* P = pred.data();
    const float* R = rot6.data();
    float* G = dpred.data();
    for (int64_t b = 0; b < B; ++b) {
      float gp[3] = {0, 0, 0}, gth = 0;
      for (int64_t t = T - 1; t >= 1; --t) {
        const int64_t o = t * B + b, op = o - B;
        const float* r = P + o * C;
        float* g = G + o * C;
        const float c = R[6 * o], s = -R[6 * o + 2];
        if (dpos)
          for (int k = 0; k < 3; ++k) gp[k] += dpos->data()[3 * o + k];
        if (drot6) gth += -s * drot6->data()[6 * o] - c * drot6->data()[6 * o + 2];
        const float cp = R[6 * op], sp = -R[6 * op + 2];
        const float vx = r[v_col], vz = r[v_col + 2];
        g[v_col] += dt * (cp * gp[0] - sp * gp[2]);
        g[v_col + 1] += dt * gp[1];
        g[v_col + 2] += dt * (sp * gp[0] + cp * gp[2]);
        g[w_col + 1] += dt * gth;
        gth += dt * (gp[0] * (-sp * vx + cp * vz) + gp[2] * (-cp * vx - sp * vz));
      }
    }
    return;
  }
  const uint32_t flags = (dpos ? 1u : 0u) | (drot6 ? 2u : 0u);
  RootPush push{to_u32(T, "root_integrate: T"),
                to_u32(B, "root_integrate: B"),
                to_u32(C, "root_integrate: C"),
                to_u32(v_col, "root_integrate: v_col"),
                to_u32(w_col, "root_integrate: w_col"),
                1,
                flags,
                dt};
  const vk::Buffer& dummy = ctx.dummy();
  ctx.sequence().dispatch(ctx.device().kernel("root_integration"),
                          {vk::in(pred.buffer()), vk::unused(dummy), vk::mode_read(rot6.buffer()),
                           vk::in(dpos ? dpos->buffer() : dummy),
                           vk::in(drot6 ? drot6->buffer() : dummy), vk::inout(dpred.buffer())},
                          push, {to_u32((B + 63) / 64, "root_integrate: workgroups"), 1, 1},
                          {30.0 * T * B, 4.0 * T * B * 20});
}

}  // namespace casg::train
