#pragma once
// GroupNorm (PyTorch nn.GroupNorm) on x [B, C, T]: channels split into `groups` groups of C/groups
// channels; each (batch, group) is normalized over its C/groups x T values (biased variance),
// then y = xhat * gamma[c] + beta[c] per channel. gamma, beta are [C], or both empty
// (affine=False). WavLM base: GroupNorm(512, 512) on its first conv layer, i.e. per-channel
// normalization over time. Runs on the layernorm kernel (shaders/norm.comp).
#include "kernels/context.hpp"

namespace casg {

void groupnorm_forward(Context& ctx, const Tensor& x, int64_t groups, const Tensor& gamma,
                       const Tensor& beta, float eps, Tensor& y);

void groupnorm_forward_cpu(const float* x, const float* gamma, const float* beta, int64_t B,
                           int64_t C, int64_t T, int64_t groups, float eps, float* y);

}  // namespace casg
