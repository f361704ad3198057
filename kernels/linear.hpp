#pragma once
// Linear layer: Y[M,out] = act(X[M,in]·Wᵀ + b), weights given in PyTorch layout [out, in].
// Packed once at load into both layouts: [in, out] for the GEMM (many rows: lanes walk output
// columns) and [out, in] as given for the GEMV path (<= 8 rows: lanes stream weight rows) and
// for the input gradient. That doubles weight memory; both paths read weights contiguously.
#include "kernels/activation.hpp"
#include "kernels/context.hpp"

namespace casg {

struct LinearWeights {
  Tensor w;     // [out, in]
  Tensor w_t;   // [in, out]
  Tensor bias;  // [out], or empty
  int64_t in = 0, out = 0;
};

// w: [out, in] row-major (PyTorch), b: [out] or nullptr.
LinearWeights pack_linear(Context& ctx, const float* w, const float* b, int64_t out, int64_t in);

void linear_forward(Context& ctx, const Tensor& x, const LinearWeights& lw, Tensor& y,
                    Activation act = Activation::none);

// Gradients of Y = X·Wᵀ + b (no activation: apply activation_backward first). Any of dx, dw_t,
// db may be null; dw_t ([in, out], the GEMM layout) and db are accumulated into (+=), as
// gradients of shared weights must be.
void linear_backward(Context& ctx, const Tensor& dy, const Tensor& x, const LinearWeights& lw,
                     Tensor* dx, Tensor* dw_t, Tensor* db);

}  // namespace casg
