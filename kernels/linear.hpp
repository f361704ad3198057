#pragma once
// Linear layer: Y[M,out] = act(X[M,in]·Wᵀ + b), weights given in PyTorch layout [out, in].
// Packed once at load into [in, out] for the GEMM (many rows: lanes walk output columns) and,
// unless only the GEMM layout is asked for, also [out, in] as given, for the GEMV path (<= 8
// rows: lanes stream weight rows) and the input gradient. Both layouts double weight memory;
// models that always run many rows at once (WavLM, CLIP) keep only the GEMM layout.
#include "kernels/activation.hpp"
#include "kernels/context.hpp"
#include "kernels/gemv_packed.hpp"

namespace casg {

struct LinearWeights {
  Tensor w;               // [out, in], or empty (GEMM layout only, or packed)
  Tensor w_t;             // [in, out], or empty (packed)
  PackedMatrix w_packed;  // [out, in] in f16 or q8 (pack_linear_quantized)
  Tensor bias;            // [out], or empty
  int64_t in = 0, out = 0;
};

// A Linear's gradients in linear_backward's layouts: dw_t [in, out] (in: the padded width) and
// db [out] (empty where the layer has no bias).
struct LinearGrads {
  Tensor w_t, b;
};

enum class LinearLayouts { both, gemm_only };

// w: [out, in] row-major (PyTorch), b: [out] or nullptr.
LinearWeights pack_linear(Context& ctx, const float* w, const float* b, int64_t out, int64_t in,
                          LinearLayouts layouts = LinearLayouts::both);
// A weight stored in f16 or q8 (kernels/weight_format.hpp): every product streams it packed
// (gemv_packed, any row count), so it takes its packed bytes on the device and no f32 copy; only
// a layer whose input width is not a multiple of 4 also keeps its dequantised values in the GEMM
// layout, which its products use. Packed layers are for inference (no linear_backward).
LinearWeights pack_linear_quantized(Context& ctx, const QuantizedMatrix& w, const float* b);

// Where linear_into reads and writes inside wider tensors: `rows` rows of x from element
// x_offset, into y from element y_offset with y_stride elements from one row to the next (0 =
// lw.out), so the result can be a column block of a wider output.
struct LinearSlice {
  int64_t rows = 0;
  int64_t x_offset = 0, y_offset = 0, y_stride = 0;
  Activation act = Activation::none;
  float beta = 0.0f;  // 1 adds the result into y
  bool with_bias = true;
};

// y = act(x·Wᵀ + b) over a slice: on packed weights when the layer has them, else on the GEMV
// path (the [out, in] rows, when kept) for few rows and the GEMM layout for more.
void linear_into(Context& ctx, const Tensor& x, const LinearWeights& lw, Tensor& y,
                 const LinearSlice& slice);

// beta = 1 adds the result into y (residual connections).
void linear_forward(Context& ctx, const Tensor& x, const LinearWeights& lw, Tensor& y,
                    Activation act = Activation::none, float beta = 0.0f);

// Gradients of Y = X·Wᵀ + b (no activation: apply activation_backward first). Any of dx, dw_t,
// db may be null; dw_t ([in, out], the GEMM layout) and db are accumulated into (+=), as
// gradients of shared weights must be.
void linear_backward(Context& ctx, const Tensor& dy, const Tensor& x, const LinearWeights& lw,
                     Tensor* dx, Tensor* dw_t, Tensor* db);

}  // namespace casg
