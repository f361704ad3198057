#pragma once
// Small ops of the CASG model (shaders/model_ops.comp), each with its CPU reference:
//   transpose_last2: x [B, R, C] -> y [B, C, R] (time-major features <-> Conv1d's [B, C, T])
//   reparameterize:  z = mu + temperature * exp(logvar / 2) * eps, stats [B, 2S] = mu | logvar,
//                    eps [B, S] (host-drawn N(0, 1), so both backends use the same noise)
#include "kernels/context.hpp"

namespace casg {

void transpose_last2(Context& ctx, const Tensor& x, Tensor& y);
void reparameterize(Context& ctx, const Tensor& stats, const Tensor& eps, float temperature,
                    Tensor& z);
// Its backward, from the sample it drew: dstats [B, 2S] += [dz | ½ dz (z − mu)] (d logvar =
// ½ dz · temperature · exp(logvar / 2) · eps, which is ½ dz (z − mu) at any temperature).
void reparameterize_backward(Context& ctx, const Tensor& stats, const Tensor& z, const Tensor& dz,
                             Tensor& dstats);

}  // namespace casg
