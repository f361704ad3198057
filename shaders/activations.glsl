// Activation codes shared by every kernel that fuses one (kernels/activation.hpp mirrors them).
#ifndef CASG_ACTIVATIONS_GLSL
#define CASG_ACTIVATIONS_GLSL

#define ACT_NONE 0u
#define ACT_RELU 1u
#define ACT_LEAKY_RELU 2u  // slope 0.01
#define ACT_ELU 3u         // alpha 1
#define ACT_GELU 4u        // exact, erf
#define ACT_QUICK_GELU 5u  // x * sigmoid(1.702 x)
#define ACT_SIGMOID 6u
#define ACT_TANH 7u

// erf by Abramowitz-Stegun 7.1.26 is too coarse (1.5e-7 abs) near 0 for a 1e-5 relative
// check, so use the single-precision rational approximation from Cephes/XLA instead.
float erf_approx(float x) {
  float xc = clamp(x, -4.0, 4.0);
  float x2 = xc * xc;
  float a = -2.72614225801306e-10;
  a = fma(a, x2, 2.77068142495902e-08);
  a = fma(a, x2, -2.10102402082508e-06);
  a = fma(a, x2, -5.69250639462346e-05);
  a = fma(a, x2, -7.34990630326855e-04);
  a = fma(a, x2, -2.95459980854025e-03);
  a = fma(a, x2, -1.60960333262415e-02);
  float bq = -1.45660718464996e-05;
  bq = fma(bq, x2, -2.13374055278905e-04);
  bq = fma(bq, x2, -1.68282697438203e-03);
  bq = fma(bq, x2, -7.37332916720468e-03);
  bq = fma(bq, x2, -1.42647390514189e-02);
  return xc * a / bq;
}

float sigmoid_f(float x) { return 1.0 / (1.0 + exp(-x)); }

float tanh_f(float x) {  // stable for large |x|, where GLSL tanh may give NaN on some drivers
  float e = exp(-2.0 * abs(x));
  float t = (1.0 - e) / (1.0 + e);
  return x < 0.0 ? -t : t;
}

float activate(float x, uint act) {
  switch (act) {
    case ACT_RELU:
      return max(x, 0.0);
    case ACT_LEAKY_RELU:
      return x > 0.0 ? x : 0.01 * x;
    case ACT_ELU:
      return x > 0.0 ? x : exp(x) - 1.0;
    case ACT_GELU:
      return 0.5 * x * (1.0 + erf_approx(x * 0.70710678118654752));
    case ACT_QUICK_GELU:
      return x * sigmoid_f(1.702 * x);
    case ACT_SIGMOID:
      return sigmoid_f(x);
    case ACT_TANH:
      return tanh_f(x);
    default:
      return x;
  }
}

#endif
