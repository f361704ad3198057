#include "kernels/activation.hpp"

#include <cmath>

#include "kernels/elementwise.hpp"

namespace casg {

static float sigmoid(float x) { return 1.0f / (1.0f + std::exp(-x)); }

float activate_cpu(float x, Activation act) {
  switch (act) {
    case Activation::relu:
      return x > 0 ? x : 0.0f;
    case Activation::leaky_relu:
      return x > 0 ? x : 0.01f * x;
    case Activation::elu:
      return x > 0 ? x : std::expm1(x);
    case Activation::gelu:
      return 0.5f * x * (1.0f + std::erf(x * 0.70710678118654752f));
    case Activation::quick_gelu:
      return x * sigmoid(1.702f * x);
    case Activation::sigmoid:
      return sigmoid(x);
    case Activation::tanh:
      return std::tanh(x);
    case Activation::none:
      break;
  }
  return x;
}

float activate_grad_cpu(float x, Activation act) {
  switch (act) {
    case Activation::relu:
      return x > 0 ? 1.0f : 0.0f;
    case Activation::leaky_relu:
      return x > 0 ? 1.0f : 0.01f;
    case Activation::elu:
      return x > 0 ? 1.0f : std::exp(x);
    case Activation::gelu:
      return 0.5f * (1.0f + std::erf(x * 0.70710678118654752f)) +
             x * 0.39894228040143268f * std::exp(-0.5f * x * x);
    case Activation::quick_gelu: {
      const float s = sigmoid(1.702f * x);
      return s + 1.702f * x * s * (1.0f - s);
    }
    case Activation::sigmoid: {
      const float s = sigmoid(x);
      return s * (1.0f - s);
    }
    case Activation::tanh: {
      const float t = std::tanh(x);
      return 1.0f - t * t;
    }
    case Activation::none:
      break;
  }
  return 1.0f;
}

void activation_forward(Context& ctx, const Tensor& x, Tensor& y, Activation act) {
  detail::elementwise(ctx, detail::EltOp::activate, static_cast<uint32_t>(act), 1, 0, x, Tensor(),
                      y);
}

void activation_backward(Context& ctx, const Tensor& x, const Tensor& dy, Tensor& dx,
                         Activation act) {
  detail::elementwise(ctx, detail::EltOp::activate_grad, static_cast<uint32_t>(act), 1, 0, x, dy,
                      dx);
}

}  // namespace casg
