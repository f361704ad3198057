#pragma once
// Elementwise activations: codes shared with shaders/activations.glsl, fused into GEMM and
// conv epilogues or run as their own op.
#include <cstdint>

#include "kernels/context.hpp"

namespace casg {

enum class Activation : uint32_t {
  none = 0,
  relu = 1,
  leaky_relu = 2,  // slope 0.01
  elu = 3,         // alpha 1
  gelu = 4,        // exact (erf)
  quick_gelu = 5,  // x * sigmoid(1.702 x)
  sigmoid = 6,
  tanh = 7,
};

float activate_cpu(float x, Activation act);
// d act(x) / dx, given the input x.
float activate_grad_cpu(float x, Activation act);

// y = act(x); y may be x (in place).
void activation_forward(Context& ctx, const Tensor& x, Tensor& y, Activation act);
// dx = dy * act'(x)
void activation_backward(Context& ctx, const Tensor& x, const Tensor& dy, Tensor& dx,
                         Activation act);

}  // namespace casg
