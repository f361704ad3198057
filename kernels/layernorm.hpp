#pragma once
// LayerNorm over the last dim: y = (x - mean) * rstd * gamma + beta, rstd = 1/sqrt(var + eps)
// with the biased variance (PyTorch nn.LayerNorm). x is [..., D] and is treated as rows x D;
// gamma and beta are [D], or both empty (elementwise_affine=False). The forward can save the
// per-row mean and rstd ([rows]) that the backward needs.
#include "kernels/context.hpp"

namespace casg {

// mean, rstd may be null (not saved), else [rows] tensors.
void layernorm_forward(Context& ctx, const Tensor& x, const Tensor& gamma, const Tensor& beta,
                       float eps, Tensor& y, Tensor* mean = nullptr, Tensor* rstd = nullptr);

// From the saved mean/rstd. dx is overwritten; dgamma, dbeta ([D]) are accumulated (+=); any may
// be null. gamma empty means no affine (then dgamma/dbeta must be null).
void layernorm_backward(Context& ctx, const Tensor& dy, const Tensor& x, const Tensor& gamma,
                        const Tensor& mean, const Tensor& rstd, Tensor* dx, Tensor* dgamma,
                        Tensor* dbeta);

// CPU references (double accumulation). gamma/beta, mean/rstd, dx/dgamma/dbeta may be null.
void layernorm_forward_cpu(const float* x, const float* gamma, const float* beta, float eps,
                           int64_t rows, int64_t D, float* y, float* mean, float* rstd);
void layernorm_backward_cpu(const float* dy, const float* x, const float* gamma, const float* mean,
                            const float* rstd, int64_t rows, int64_t D, float* dx, float* dgamma,
                            float* dbeta);

namespace detail {
// The norms' optional affine: gamma and beta of n values each, or both empty.
void expect_affine(const char* op, const Tensor& gamma, const Tensor& beta, int64_t n);
// One shaders/norm.comp dispatch: rows of D floats, affine index (row % G) * Cg + i / gdiv.
void norm_rows(Context& ctx, const Tensor& x, const Tensor& gamma, const Tensor& beta, float eps,
               int64_t rows, int64_t D, int64_t G, int64_t Cg, int64_t gdiv, Tensor& y,
               Tensor* mean, Tensor* rstd);
}  // namespace detail

}  // namespace casg
