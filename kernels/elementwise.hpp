#pragma once
// Elementwise arithmetic. x1 may be shorter than x0 and is then broadcast by repetition
// (x1[i % x1.numel()]), e.g. a bias row added to every row.
#include "kernels/context.hpp"

namespace casg {

void add(Context& ctx, const Tensor& x0, const Tensor& x1, Tensor& y);  // y = x0 + x1
void axpby(Context& ctx, float alpha, const Tensor& x0, float beta, const Tensor& x1, Tensor& y);
void mul(Context& ctx, const Tensor& x0, const Tensor& x1, Tensor& y);          // y = x0 * x1
void scale(Context& ctx, const Tensor& x, float alpha, float beta, Tensor& y);  // alpha x + beta

namespace detail {
enum class EltOp : uint32_t { activate = 0, activate_grad = 1, axpby = 2, mul = 3, scale = 4 };
// One elementwise dispatch (shared by activation.cpp); x1 may be empty.
void elementwise(Context& ctx, EltOp op, uint32_t act, float alpha, float beta, const Tensor& x0,
                 const Tensor& x1, Tensor& y);
}  // namespace detail

}  // namespace casg
