#include "kernels/transpose.hpp"

#include <algorithm>

#include "core/error.hpp"
#include "runtime/kernel.hpp"

namespace casg {
namespace {

struct TransposePush {
  uint32_t rows, cols, tiles_c;
};

}  // namespace

void transpose_cpu(const float* x, int64_t B, int64_t rows, int64_t cols, float* y) {
  constexpr int64_t kTile = 32;  // blocked so both sides stay in cache lines
  for (int64_t b = 0; b < B; ++b) {
    const float* xb = x + b * rows * cols;
    float* yb = y + b * rows * cols;
    for (int64_t r0 = 0; r0 < rows; r0 += kTile)
      for (int64_t c0 = 0; c0 < cols; c0 += kTile)
        for (int64_t r = r0; r < std::min(rows, r0 + kTile); ++r)
          for (int64_t c = c0; c < std::min(cols, c0 + kTile); ++c) yb[c * rows + r] = xb[r * cols + c];
  }
}

void transpose(Context& ctx, const Tensor& x, Tensor& y) {
  check(x.rank() == 2 || x.rank() == 3,
        "transpose: input " + shape_str(x.shape()) + " is not [rows, cols] or [B, rows, cols]");
  const int64_t B = x.rank() == 3 ? x.dim(0) : 1, rows = x.dim(-2), cols = x.dim(-1);
  expect_shape("transpose", "output", y,
               x.rank() == 3 ? Shape{B, cols, rows} : Shape{cols, rows});
  if (x.numel() == 0) return;
  if (ctx.is_cpu()) {
    transpose_cpu(x.data(), B, rows, cols, y.data());
    return;
  }
  check(rows <= INT32_MAX && cols <= INT32_MAX && B <= 65535, "transpose: too large");
  // 8 x 8 tiles: one subgroup-sized row of lanes reads 8 consecutive floats per step.
  const uint32_t tiles_r = uint32_t((rows + 7) / 8), tiles_c = uint32_t((cols + 7) / 8);
  const uint64_t tiles = uint64_t(tiles_r) * tiles_c;
  const uint32_t gx = uint32_t(std::min<uint64_t>(tiles, 65535)), gy = uint32_t((tiles + gx - 1) / gx);
  check(gy <= 65535, "transpose: too many tiles");
  TransposePush push{uint32_t(rows), uint32_t(cols), tiles_c};
  // One batch element per z; its offset is b * rows * cols inside the shader.
  ctx.sequence().dispatch(ctx.device().kernel("transpose"), {vk::in(x.buffer()), vk::out(y.buffer())},
                          push, {gx, gy, uint32_t(B)}, {0.0, 8.0 * double(x.numel())});
}

}  // namespace casg
