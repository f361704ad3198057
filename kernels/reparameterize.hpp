#pragma once
// The VAE's sampling step (shaders/reparameterize.comp), with its CPU reference:
//   z = mu + temperature * exp(logvar / 2) * eps, stats [B, 2S] = mu | logvar, eps [B, S]
//   (host-drawn N(0, 1), so both backends use the same noise).
#include "kernels/context.hpp"

namespace casg {

void reparameterize(Context& ctx, const Tensor& stats, const Tensor& eps, float temperature,
                    Tensor& z);

// Its backward, from the sample it drew: dstats [B, 2S] += [dz | ½ dz (z − mu)] (d logvar =
// ½ dz · temperature · exp(logvar / 2) · eps, which is ½ dz (z − mu) at any temperature): a
// composite of elementwise ops, whose CPU references are theirs.
void reparameterize_backward(Context& ctx, const Tensor& stats, const Tensor& z, const Tensor& dz,
                             Tensor& dstats);

void reparameterize_cpu(const float* stats, const float* eps, int64_t B, int64_t S,
                        float temperature, float* z);

}  // namespace casg
