#pragma once
// Mean over time: x [B, T, C] -> y [B, C] (e.g. pooling utterance features), and its backward,
// which broadcasts dy / T over time. Kernel: shaders/mean_time.comp.
#include "kernels/context.hpp"

namespace casg {

void mean_time_forward(Context& ctx, const Tensor& x, Tensor& y);
// dx [B, T, C] = dy[b, c] / T (overwritten).
void mean_time_backward(Context& ctx, const Tensor& dy, Tensor& dx);

void mean_time_forward_cpu(const float* x, int64_t B, int64_t T, int64_t C, float* y);
void mean_time_backward_cpu(const float* dy, int64_t B, int64_t T, int64_t C, float* dx);

}  // namespace casg
