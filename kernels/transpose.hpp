#pragma once
// 2-D transpose y[c, r] = x[r, c] of the leading [rows, cols] block of each batch element, x
// and y contiguous: x [B, rows, cols] -> y [B, cols, rows] (or rank 2 without B). Switches
// channel-major conv features [C, T] and time-major rows [T, C] (WavLM's conv stack and its
// positional conv run on [C, T]; LayerNorm and linear layers on [T, C]).
#include "kernels/context.hpp"

namespace casg {

void transpose(Context& ctx, const Tensor& x, Tensor& y);

void transpose_cpu(const float* x, int64_t B, int64_t rows, int64_t cols, float* y);

}  // namespace casg
