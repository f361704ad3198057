#pragma once
// 1-D convolution in PyTorch layout: x [B, Cin, T], weight [Cout, Cin/groups, K], bias [Cout]
// (optional), y [B, Cout, Tout] with Tout = (T + pad_left + pad_right - dilation*(K-1) - 1) /
// stride + 1. Padding is zero or replicate (edge value repeated), with separate left and right
// amounts (PyTorch's padding='same' with even K, and causal convs, need them unequal).
//
// The Vulkan kernel is a GEMM with the im2col matrix never stored: A = W [Cout, Cin/g*K] (rows
// contiguous), B = x windows. Lanes own consecutive output steps, so every x load is SG
// consecutive floats (stride 1); weights are loaded SG at a time and shuffled, as in gemm.comp.
// Backward: dw has the same shape of kernel with roles swapped (conv1d_dw.comp); dx at stride 1
// is the forward kernel run on dy with the weight flipped and transposed, folded back onto x's
// elements (replicate padding sends the pads' gradient to the edge elements); dx at stride > 1
// is a plain per-element gather (slower).
#include "kernels/activation.hpp"
#include "kernels/context.hpp"
#include "kernels/variants.hpp"

namespace casg {

enum class Padding : uint32_t { zero = 0, replicate = 1 };

struct Conv1dArgs {
  int64_t stride = 1, dilation = 1, groups = 1;
  int64_t pad_left = 0, pad_right = 0;
  Padding padding = Padding::zero;
  Activation act = Activation::none;  // fused into the forward's epilogue
};

struct Conv1dDims {
  int64_t batch = 1, in_channels = 0, length = 0, out_channels = 0, kernel = 0;
};

// Tout for input length T and kernel size K; throws casg::Error if it would be < 1.
int64_t conv1d_output_length(int64_t T, int64_t K, const Conv1dArgs& a);

// y = act(conv(x, w) + bias). bias may be empty. With the device's tile (kernels/tuner.hpp), or
// the given one (tests, benchmarks, the tuner; the CPU backend has none).
void conv1d_forward(Context& ctx, const Tensor& x, const Tensor& w, const Tensor& bias, Tensor& y,
                    const Conv1dArgs& args);
void conv1d_forward(Context& ctx, const Tensor& x, const Tensor& w, const Tensor& bias, Tensor& y,
                    const Conv1dArgs& args, const TileVariant& tile);

// Gradients of y = conv(x, w) + bias (no activation: apply activation_backward first). dy is
// [B, Cout, Tout]. dx (overwritten), dw (+=) and db (+=) may each be null.
void conv1d_backward(Context& ctx, const Tensor& dy, const Tensor& x, const Tensor& w, Tensor* dx,
                     Tensor* dw, Tensor* db, const Conv1dArgs& args);

// CPU references (im2col + Eigen GEMM per batch and group) on raw arrays.
void conv1d_forward_cpu(const Conv1dDims& d, const Conv1dArgs& a, const float* x, const float* w,
                        const float* bias, float* y);
// dx may be null (overwritten); dw, db may be null (accumulated).
void conv1d_backward_cpu(const Conv1dDims& d, const Conv1dArgs& a, const float* dy, const float* x,
                         const float* w, float* dx, float* dw, float* db);

}  // namespace casg
