#version 450
// Elementwise ops over n floats, chosen by p.op (kernels/elementwise.hpp lists them):
// memory-bound, so one pipeline with a switch costs nothing next to the loads.
#extension GL_GOOGLE_include_directive : require
#include "activations.glsl"

layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer X0 { float x0[]; };
layout(std430, binding = 1) readonly buffer X1 { float x1[]; };
layout(std430, binding = 2) buffer Y { float y[]; };

layout(push_constant) uniform Push {
  uint n;
  uint op;
  uint act;
  float alpha, beta;
  uint x1_period;  // x1 is broadcast: element i reads x1[i % x1_period]
}
p;

#define OP_ACTIVATE 0u       // y = act(x0)
#define OP_ACTIVATE_GRAD 1u  // y = x1 * act'(x0)
#define OP_AXPBY 2u          // y = alpha * x0 + beta * x1
#define OP_MUL 3u            // y = x0 * x1
#define OP_SCALE 4u          // y = alpha * x0 + beta

float activate_grad(float x, uint act) {
  switch (act) {
    case ACT_RELU:
      return x > 0.0 ? 1.0 : 0.0;
    case ACT_LEAKY_RELU:
      return x > 0.0 ? 1.0 : 0.01;
    case ACT_ELU:
      return x > 0.0 ? 1.0 : exp(x);
    case ACT_GELU: {
      float cdf = 0.5 * (1.0 + erf_approx(x * 0.70710678118654752));
      return cdf + x * 0.39894228040143268 * exp(-0.5 * x * x);
    }
    case ACT_QUICK_GELU: {
      float s = sigmoid_f(1.702 * x);
      return s + 1.702 * x * s * (1.0 - s);
    }
    case ACT_SIGMOID: {
      float s = sigmoid_f(x);
      return s * (1.0 - s);
    }
    case ACT_TANH: {
      float t = tanh_f(x);
      return 1.0 - t * t;
    }
    default:
      return 1.0;
  }
}

void main() {
  const uint i = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * 256;
  if (i >= p.n) return;
  const uint j = p.x1_period > 0 ? i % p.x1_period : i;
  switch (p.op) {
    case OP_ACTIVATE:
      y[i] = activate(x0[i], p.act);
      break;
    case OP_ACTIVATE_GRAD:
      y[i] = x1[j] * activate_grad(x0[i], p.act);
      break;
    case OP_AXPBY:
      y[i] = p.alpha * x0[i] + p.beta * x1[j];
      break;
    case OP_MUL:
      y[i] = x0[i] * x1[j];
      break;
    case OP_SCALE:
      y[i] = p.alpha * x0[i] + p.beta;
      break;
  }
}
