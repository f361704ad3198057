#include "kernels/rel_pos_gate.hpp"

#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "runtime/kernel.hpp"

namespace casg {
namespace {

struct GatePush {
  uint32_t H, T, Tk;
  float masked;
};

float sigmoid(float x) { return 1.0f / (1.0f + std::exp(-x)); }

}  // namespace

void rel_pos_gate_cpu(const float* rel, const float* logits, const float* gru_const, int64_t H,
                      int64_t T, int64_t Tk, float* out) {
  for (int64_t h = 0; h < H; ++h)
    for (int64_t i = 0; i < T; ++i) {
      const float a = sigmoid(logits[(i * H + h) * 2]), b = sigmoid(logits[(i * H + h) * 2 + 1]);
      const float gate = a * (b * gru_const[h] - 1.0f) + 2.0f;
      float* row = out + (h * T + i) * Tk;
      for (int64_t j = 0; j < T; ++j) row[j] = gate * rel[(j - i + T - 1) * H + h];
      for (int64_t j = T; j < Tk; ++j) row[j] = kMasked;
    }
}

void rel_pos_gate(Context& ctx, const Tensor& rel, const Tensor& logits, const Tensor& gru_const,
                  Tensor& out) {
  check(out.rank() == 3 && out.dim(2) >= out.dim(1),
        "rel_pos_gate: output " + shape_str(out.shape()) + " is not [H, T, Tk >= T]");
  const int64_t H = out.dim(0), T = out.dim(1), Tk = out.dim(2);
  expect_shape("rel_pos_gate", "rel", rel, {2 * T - 1, H});
  expect_shape("rel_pos_gate", "logits", logits, {T, H, 2});
  expect_shape("rel_pos_gate", "gru_const", gru_const, {H});
  if (T == 0 || H == 0) return;
  if (ctx.is_cpu()) {
    rel_pos_gate_cpu(rel.data(), logits.data(), gru_const.data(), H, T, Tk, out.data());
    return;
  }
  check(T <= 65535 && H <= 65535 && Tk <= 65535 * 256, "rel_pos_gate: too large");
  // x: 256 columns per workgroup; y: row i; z: head h.
  const uint32_t row_groups = uint32_t((Tk + 255) / 256);
  GatePush push{uint32_t(H), uint32_t(T), uint32_t(Tk), kMasked};
  ctx.sequence().dispatch(ctx.device().kernel("rel_pos_gate"),
                          {vk::in(rel.buffer()), vk::in(logits.buffer()),
                           vk::in(gru_const.buffer()), vk::out(out.buffer())},
                          push, {row_groups, uint32_t(T), uint32_t(H)},
                          {double(out.numel()), 4.0 * double(out.numel())});
}

}  // namespace casg
