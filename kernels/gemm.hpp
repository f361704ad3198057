#pragma once
// GEMM: C[M,N] = act(alpha * op(A)·B + bias + beta * C). B is stored [K,N]; A is [M,K], or
// [K,M] with trans_a; trans_b reads B stored [N,K]. Linear layers, their gradients and the DFT
// all reduce to this.
#include "kernels/activation.hpp"
#include "kernels/context.hpp"

namespace casg {

struct GemmArgs {
  int64_t M = 0, N = 0, K = 0;
  bool trans_a = false, trans_b = false;  // not both
  float alpha = 1.0f, beta = 0.0f;
  Activation act = Activation::none;
  // Element offsets into the buffers, and C's row stride (0 = N), so a GEMM can read a slice of
  // one tensor or write a column block of a wider one.
  int64_t a_offset = 0, b_offset = 0, c_offset = 0, ldc = 0;
};

// Whether a product of `rows` rows against a B stored [N,K] (trans_b) runs on the GEMV kernels,
// which stream B's rows (gemv_m8 is the widest); a caller holding a weight in both layouts picks
// the [N,K] one for such products.
constexpr bool takes_gemv_path(int64_t rows) { return rows <= 8; }

// The two families of GPU GEMM kernels (a tuner will choose between them per device and shape):
//   register_tiles: gemm.comp, one subgroup per workgroup, each lane a register tile, no shared
//     memory: how llvmpipe (lavapipe) runs compute fastest;
//   shared_tiles: gemm_tiled.comp, 16 x 16 workgroups staging 64 x 64 tiles in shared memory:
//     what discrete GPUs need. It needs 256 invocations per workgroup.
// Products of few rows against a B stored [N,K] take the GEMV kernels in both.
enum class GemmVariant { register_tiles, shared_tiles };

// The variant gemm() uses on this device: CASG_GEMM=register or CASG_GEMM=tiled if set (any
// other value throws), else register_tiles on CPU devices and on devices without 256
// invocations per workgroup, shared_tiles on GPUs.
GemmVariant gemm_variant(const vk::DeviceInfo& device);

// bias may be empty (no bias); it has N elements. The variant picks the GPU kernels.
void gemm(Context& ctx, const Tensor& a, const Tensor& b, const Tensor& bias, Tensor& c,
          const GemmArgs& args, GemmVariant variant);
// With the device's variant (gemm_variant, chosen once per process).
void gemm(Context& ctx, const Tensor& a, const Tensor& b, const Tensor& bias, Tensor& c,
          const GemmArgs& args);

// The CPU reference (Eigen), on raw row-major arrays.
void gemm_cpu(const float* a, const float* b, const float* bias, float* c, const GemmArgs& args);

}  // namespace casg
