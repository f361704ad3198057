#include "kernels/transpose.hpp"

#include <algorithm>
#include <cstring>

#include "core/error.hpp"
#include "kernels/parallel.hpp"
#include "runtime/kernel.hpp"

namespace casg {
namespace {

struct TransposePush {
  uint32_t rows, cols, inner, tiles_c, n, out_rows;
};

}  // namespace

void transpose_cpu(const float* x, int64_t B, int64_t rows, int64_t cols, int64_t inner, float* y,
                   int64_t out_rows) {
  constexpr int64_t kTile = 32;  // blocked so both sides stay in cache lines
  const int64_t ld = out_rows > 0 ? out_rows : rows, tiles = (rows + kTile - 1) / kTile;
  // One part per (batch, band of kTile input rows): each writes its own output columns.
  auto band = [&](int64_t part) {
    const int64_t b = part / tiles, r0 = part % tiles * kTile, r1 = std::min(rows, r0 + kTile);
    const float* xb = x + b * rows * cols * inner;
    float* yb = y + b * ld * cols * inner;
    if (inner > 1) {
      for (int64_t r = r0; r < r1; ++r)
        for (int64_t c = 0; c < cols; ++c)
          std::memcpy(yb + (c * ld + r) * inner, xb + (r * cols + c) * inner, size_t(inner) * 4);
      return;
    }
    for (int64_t c0 = 0; c0 < cols; c0 += kTile)
      for (int64_t r = r0; r < r1; ++r)
        for (int64_t c = c0; c < std::min(cols, c0 + kTile); ++c) yb[c * ld + r] = xb[r * cols + c];
  };
  if (B * rows * cols * inner < kParallelBlock) {
    for (int64_t part = 0; part < B * tiles; ++part) band(part);
    return;
  }
  parallel_for(B * tiles, band);
}

void transpose_blocks(Context& ctx, const Tensor& x, int64_t rows, int64_t cols, int64_t inner,
                      Tensor& y, int64_t out_rows) {
  if (out_rows == 0) out_rows = rows;
  check(rows >= 1 && cols >= 1 && inner >= 1 && x.numel() % (rows * cols * inner) == 0,
        "transpose: " + shape_str(x.shape()) + " is not a whole number of [" +
            std::to_string(rows) + ", " + std::to_string(cols) + ", " + std::to_string(inner) +
            "] blocks");
  check(out_rows >= rows, "transpose: out_rows smaller than rows");
  const int64_t B = x.numel() / (rows * cols * inner);
  check(y.numel() == B * out_rows * cols * inner,
        "transpose: output " + shape_str(y.shape()) + " does not hold " +
            std::to_string(B * out_rows * cols * inner) + " floats");
  if (ctx.is_cpu()) {
    transpose_cpu(x.data(), B, rows, cols, inner, y.data(), out_rows);
    return;
  }
  check(y.numel() <= INT32_MAX && B <= 65535, "transpose: too large");
  vk::Groups groups;
  TransposePush push{uint32_t(rows), uint32_t(cols), uint32_t(inner), 0, 0, uint32_t(out_rows)};
  if (inner == 1) {  // 8 x 8 tiles through shared memory, one batch element per z
    const uint32_t tiles_r = uint32_t((rows + 7) / 8), tiles_c = uint32_t((cols + 7) / 8);
    const uint64_t tiles = uint64_t(tiles_r) * tiles_c;
    const uint32_t gx = uint32_t(std::min<uint64_t>(tiles, 65535));
    groups = {gx, uint32_t((tiles + gx - 1) / gx), uint32_t(B)};
    push.tiles_c = tiles_c;
  } else {  // contiguous runs of `inner` on both sides: flat, 64 elements per workgroup
    const uint64_t wg = (uint64_t(x.numel()) + 63) / 64;
    const uint32_t gx = uint32_t(std::min<uint64_t>(wg, 65535));
    groups = {gx, uint32_t((wg + gx - 1) / gx), 1};
    push.n = uint32_t(x.numel());
  }
  check(groups.y <= 65535, "transpose: too many workgroups");
  // A padded output keeps its pad rows; a partial write is still a write for hazard tracking.
  ctx.sequence().dispatch(ctx.device().kernel("transpose"),
                          {vk::in(x.buffer()), vk::out(y.buffer())}, push, groups,
                          {0.0, 8.0 * double(x.numel())});
}

void transpose(Context& ctx, const Tensor& x, Tensor& y) {
  check(x.rank() == 2 || x.rank() == 3,
        "transpose: input " + shape_str(x.shape()) + " is not [rows, cols] or [B, rows, cols]");
  const int64_t B = x.rank() == 3 ? x.dim(0) : 1, rows = x.dim(-2), cols = x.dim(-1);
  expect_shape("transpose", "output", y, x.rank() == 3 ? Shape{B, cols, rows} : Shape{cols, rows});
  if (x.numel() == 0) return;
  transpose_blocks(ctx, x, rows, cols, 1, y);
}

}  // namespace casg
