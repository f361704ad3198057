#version 450
// Optimizer kernels over one parameter tensor (train/optimizer.hpp), chosen by p.mode:
//   mode 0 adam: g = grad (· clip coefficient read from coef[0] when CLIP is set)
//                [Adam: g += wd·param]  m = b1 m + (1 − b1) g   v = b2 v + (1 − b2) g²
//                [AdamW: param *= 1 − lr·wd]
//                param −= k · m / (sqrt(v) / v_div + eps), or k · m with MOMENTUM_ONLY: k,
//                v_div from train::adam_step (Adam: lr / bc1, sqrt(bc2); RAdam's rectification)
//   mode 1 clip: grad *= coef[0]
//   mode 2 zero: grad = 0
//   mode 3 coef: coef[0] = min(1, max_norm / (sqrt(coef[1]) + 1e-6)) from the norm² in coef[1]
//                (one lane; torch.nn.utils.clip_grad_norm_'s coefficient)
// Variants declare what their modes touch, so the runtime can check each dispatch's in / out
// labels against the shader: adam_update (-DUPDATE, mode 0) only reads grad and coef;
// adam_grads (-DGRADS, modes 1 and 2) only reads coef; adam (mode 3) writes coef.
#if defined(UPDATE)
#define GRAD_ACCESS readonly
#define COEF_ACCESS readonly
#elif defined(GRADS)
#define GRAD_ACCESS
#define COEF_ACCESS readonly
#else
#define GRAD_ACCESS
#define COEF_ACCESS
#endif
layout(local_size_x = 256) in;
layout(std430, binding = 0) buffer Param_ { float param[]; };
layout(std430, binding = 1) GRAD_ACCESS buffer Grad_ { float grad[]; };
layout(std430, binding = 2) buffer M_ { float m[]; };
layout(std430, binding = 3) buffer V_ { float v[]; };
layout(std430, binding = 4) COEF_ACCESS buffer Coef_ { float coef[]; };

layout(push_constant) uniform Push {
  uint n, mode, flags;
  float lr, b1, b2, eps, wd, k, v_div, max_norm;
}
p;

#define CLIP 1u
#define DECOUPLED 2u
#define MOMENTUM_ONLY 4u

void main() {
  const uint i = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * 256u;
#if !defined(UPDATE) && !defined(GRADS)
  if (p.mode == 3u) {
    if (i == 0u) coef[0] = min(1.0, p.max_norm / (sqrt(coef[1]) + 1e-6));
    return;
  }
#endif
  if (i >= p.n) return;
#if !defined(UPDATE)
  if (p.mode == 2u) {
    grad[i] = 0.0;
    return;
  }
  if (p.mode == 1u) {
    grad[i] *= coef[0];
    return;
  }
#endif
  float g = grad[i];
  if ((p.flags & CLIP) != 0u) g *= coef[0];
  float w = param[i];
  if ((p.flags & DECOUPLED) == 0u)
    g += p.wd * w;
  else
    w *= 1.0 - p.lr * p.wd;
  const float mi = p.b1 * m[i] + (1.0 - p.b1) * g;
  const float vi = p.b2 * v[i] + (1.0 - p.b2) * g * g;
  m[i] = mi;
  v[i] = vi;
  param[i] =
      (p.flags & MOMENTUM_ONLY) != 0u ? w - p.k * mi : w - p.k * mi / (sqrt(vi) / p.v_div + p.eps);
}
