#pragma once
// GEMM: C[M,N] = act(alpha * op(A)·B + bias + beta * C). B is stored [K,N]; A is [M,K], or
// [K,M] with trans_a; trans_b reads B stored [N,K]. Linear layers, their gradients and the DFT
// all reduce to this.
#include "kernels/activation.hpp"
#include "kernels/context.hpp"
#include "kernels/variants.hpp"

namespace casg {

struct GemmArgs {
  int64_t M = 0, N = 0, K = 0;
  bool trans_a = false, trans_b = false;  // not both
  float alpha = 1.0f, beta = 0.0f;
  Activation act = Activation::none;
  // Element offsets into the buffers, and C's row stride (0 = N), so a GEMM can read a slice of
  // one tensor or write a column block of a wider one.
  int64_t a_offset = 0, b_offset = 0, c_offset = 0, ldc = 0;
  // A batch of independent products of these shapes in one dispatch (the grid's z: attention
  // heads, batch items): product z reads and writes at the offsets above plus z times these
  // element strides.
  int64_t batch = 1, a_stride = 0, b_stride = 0, c_stride = 0;
};

// Whether a product of `rows` rows against a B stored [N,K] (trans_b) runs on the GEMV kernels,
// which stream B's rows (gemv_m8 is the widest); a caller holding a weight in both layouts picks
// the [N,K] one for such products.
constexpr bool takes_gemv_path(int64_t rows) { return rows <= 8; }

// With the device's variants (kernels/tuner.hpp: its cache, its timing, or the default, chosen
// once per process). bias may be empty (no bias); it has N elements.
void gemm(Context& ctx, const Tensor& a, const Tensor& b, const Tensor& bias, Tensor& c,
          const GemmArgs& args);
// With the given variants (tests, benchmarks, the tuner); the CPU backend has none.
void gemm(Context& ctx, const Tensor& a, const Tensor& b, const Tensor& bias, Tensor& c,
          const GemmArgs& args, const KernelVariants& variants);

// The CPU reference (Eigen), on raw row-major arrays.
void gemm_cpu(const float* a, const float* b, const float* bias, float* c, const GemmArgs& args);

}  // namespace casg
