#pragma once
// Softmax over the last dim, numerically stable (max subtracted). x is [..., D], treated as
// rows x D. The backward needs only the forward's output y.
#include "kernels/context.hpp"

namespace casg {

void softmax_forward(Context& ctx, const Tensor& x, Tensor& y);
// dx = y * (dy - sum(dy * y)) per row; dx is overwritten.
void softmax_backward(Context& ctx, const Tensor& y, const Tensor& dy, Tensor& dx);

void softmax_forward_cpu(const float* x, int64_t rows, int64_t D, float* y);
void softmax_backward_cpu(const float* y, const float* dy, int64_t rows, int64_t D, float* dx);

}  // namespace casg
