#pragma once
// Linear layer: Y[M,out] = act(X[M,in]·Wᵀ + b), weights given in PyTorch layout [out, in].
// Packed once at load into [in, out] for the GEMM (many rows: lanes walk output columns) and,
// unless only the GEMM layout is asked for, also [out, in] as given, for the GEMV path (<= 8
// rows: lanes stream weight rows) and the input gradient. Both layouts double weight memory;
// models that always run many rows at once (WavLM, CLIP) keep only the GEMM layout.
#include "kernels/activation.hpp"
#include "kernels/context.hpp"

namespace casg {

struct LinearWeights {
  Tensor w;     // [out, in], or empty (GEMM layout only)
  Tensor w_t;   // [in, out]
  Tensor bias;  // [out], or empty
  int64_t in = 0, out = 0;
};

enum class LinearLayouts { both, gemm_only };

// w: [out, in] row-major (PyTorch), b: [out] or nullptr.
LinearWeights pack_linear(Context& ctx, const float* w, const float* b, int64_t out, int64_t in,
                          LinearLayouts layouts = LinearLayouts::both);

// beta = 1 adds the result into y (residual connections).
void linear_forward(Context& ctx, const Tensor& x, const LinearWeights& lw, Tensor& y,
                    Activation act = Activation::none, float beta = 0.0f);

// Gradients of Y = X·Wᵀ + b (no activation: apply activation_backward first). Any of dx, dw_t,
// db may be null; dw_t ([in, out], the GEMM layout) and db are accumulated into (+=), as
// gradients of shared weights must be.
void linear_backward(Context& ctx, const Tensor& dy, const Tensor& x, const LinearWeights& lw,
                     Tensor* dx, Tensor* dw_t, Tensor* db);

}  // namespace casg
