#pragma once
// Vector quantization: for each row x_i of x [N, D], the nearest code of a codebook [K, D] in
// squared L2 distance (ties go to the lowest index) and that code's vector. One fused Vulkan
// kernel computes ‖c‖² − 2 x·c with a GEMM-shaped tile (‖x‖² does not change the argmin), keeps
// the running argmin in registers and writes the index and the quantized row: no [N, K]
// distance matrix in memory.
//
// Indices are returned as float32 values (Tensor is float-only); they are exact integers for
// K < 2^24. Cast with static_cast<int32_t>.
#include "kernels/context.hpp"
#include "kernels/variants.hpp"

namespace casg {

struct VqCodebook {
  Tensor codes;    // [K, D], as given (the quantized rows are copied from here)
  Tensor codes_t;  // [D, K], packed for contiguous loads
  Tensor norms;    // [K], ‖c_k‖², computed once on the host
  int64_t K = 0, D = 0;
};

// codes: [K, D] row-major (e.g. an EMA codebook's embedding weight).
VqCodebook pack_codebook(Context& ctx, const float* codes, int64_t K, int64_t D);

// x [..., D] (N = x.numel() / D rows); indices [N] (float-valued); quantized, if given, has x's
// element count and receives codes[indices[i]] per row.
// With the device's tile (kernels/tuner.hpp), or the given one (tests, benchmarks, the tuner).
void vq_search(Context& ctx, const Tensor& x, const VqCodebook& cb, Tensor& indices,
               Tensor* quantized = nullptr);
void vq_search(Context& ctx, const Tensor& x, const VqCodebook& cb, Tensor& indices,
               Tensor* quantized, const TileVariant& tile);

}  // namespace casg
