#pragma once
// Transposes of contiguous tensors:
//   transpose: x [B, rows, cols] -> y [B, cols, rows] (or rank 2 without B). Switches
//     channel-major conv features [C, T] and time-major rows [T, C] (WavLM's conv stack and
//     positional conv run on [C, T]; LayerNorm and linear layers on [T, C]).
//   transpose_blocks: x viewed as [B, rows, cols, inner] -> y [B, cols, rows, inner], e.g. the
//     heads of a projection [T, H, hd] -> [H, T, hd] so each head is one contiguous [T, hd].
#include "kernels/context.hpp"

namespace casg {

void transpose(Context& ctx, const Tensor& x, Tensor& y);
// x and y hold B * rows * cols * inner floats (any shape); B is implied.
void transpose_blocks(Context& ctx, const Tensor& x, int64_t rows, int64_t cols, int64_t inner,
                      Tensor& y);

void transpose_cpu(const float* x, int64_t B, int64_t rows, int64_t cols, int64_t inner, float* y);

}  // namespace casg
