#pragma once
// The least-squares GAN loss (Mao et al. 2017; as Ginosar et al. 2019 and Yoon et al. 2020 train
// their gesture discriminators) over a discriminator's scores, target 1 for "recorded" and 0 for
// "generated" (train/adversary):
//   loss[index] += weight · mean((s − target)²),  grad += weight · 2 (s − target) / n
// shaders/lsgan.comp writes each element's square and gradient; the mean is reduce_sum's (fixed
// order, so a value is bitwise reproducible on one backend).
#include "kernels/context.hpp"

namespace casg {

// scores: any non-empty shape (n elements); loss: a small value tensor with index inside it;
// grad (may be null): scores' shape, accumulated into.
void lsgan_loss(Context& ctx, const Tensor& scores, float target, float weight, Tensor& loss,
                int64_t index, Tensor* grad);

// CPU reference of the shader: term[i] = (s_i − target)², grad[i] += grad_scale · 2 (s_i −
// target) when grad is not null.
void lsgan_terms_cpu(const float* scores, int64_t n, float target, float grad_scale, float* term,
                     float* grad);

}  // namespace casg
