#pragma once
// Transposes of contiguous tensors:
//   transpose: x [B, rows, cols] -> y [B, cols, rows] (or rank 2 without B). Switches
//     channel-major conv features [C, T] and time-major rows [T, C] (WavLM's conv stack and
//     positional conv run on [C, T]; LayerNorm and linear layers on [T, C]).
//   transpose_blocks: x viewed as [B, rows, cols, inner] -> y [B, cols, out_rows, inner]
//     (out_rows >= rows; rows past `rows` are left as they are), e.g. the heads of a projection
//     [T, H, hd] -> [H, T, hd] so each head is one contiguous [T, hd] (or [Tp, hd], padded).
#include "kernels/context.hpp"

namespace casg {

void transpose(Context& ctx, const Tensor& x, Tensor& y);
// x holds B * rows * cols * inner floats (any shape; B is implied), y B * cols * out_rows * inner
// (out_rows 0: rows).
void transpose_blocks(Context& ctx, const Tensor& x, int64_t rows, int64_t cols, int64_t inner,
                      Tensor& y, int64_t out_rows = 0);

void transpose_cpu(const float* x, int64_t B, int64_t rows, int64_t cols, int64_t inner, float* y,
                   int64_t out_rows = 0);

}  // namespace casg
