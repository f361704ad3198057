#pragma once
// Products on packed weights: C[M,N] = act(alpha · A[M,K]·Wᵀ + bias + beta · C), W [N,K] in f16
// or q8 (kernels/weight_format.hpp), A and C fp32. gemv.comp's products with fewer bytes per
// weight (shaders/gemv_packed.comp), for any M: the rows in blocks of up to 8, each block
// streaming W once (so more rows re-read W from cache, where the f32 GEMM reuses registers).
#include "kernels/context.hpp"
#include "kernels/gemm.hpp"
#include "kernels/weight_format.hpp"

namespace casg {

// A QuantizedMatrix on a backend, packed once at load. The 32-bit words travel in a tensor's
// 4-byte elements, copied bit for bit (Context::from copies bytes), never read as floats.
struct PackedMatrix {
  WeightFormat format = WeightFormat::f16;
  int64_t rows = 0, cols = 0;
  Tensor words;   // [rows, words_per_row]
  Tensor scales;  // q8: [rows, padded_cols / 32]; f16: empty
};

PackedMatrix pack_matrix(Context& ctx, const QuantizedMatrix& q);

// args: N = w.rows, K = w.cols; alpha, beta, act, a_offset (a multiple of 4), c_offset
// and ldc as for gemm(); trans_a, trans_b, b_offset and batch must be left at their defaults (W
// is whole, [N,K]). bias is empty or [N]. With the device's variants (kernels/tuner.hpp), or the
// given ones.
void gemv_packed(Context& ctx, const Tensor& a, const PackedMatrix& w, const Tensor& bias,
                 Tensor& c, const GemmArgs& args);
void gemv_packed(Context& ctx, const Tensor& a, const PackedMatrix& w, const Tensor& bias,
                 Tensor& c, const GemmArgs& args, const KernelVariants& variants);

}  // namespace casg
