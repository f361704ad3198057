#version 450
// Elementwise loss terms and gradients (train/losses.hpp): per element the loss term (summed
// afterwards by reduce.comp) and d loss / d input, scaled by p.scale (lambda / count).
//   mode 0 mse:  term = w d², grad = 2 scale w d            (d = pred − target)
//   mode 1 l1:   term = w |d|, grad = scale w sign(d)
//   mode 2 kl:   element (b, s) of mu | logvar [B, 2S]: term = ½(mu² + e^lv − 1 − lv),
//                grad mu = scale mu, grad lv = scale ½(e^lv − 1)
//   mode 3 accel_l1: x viewed [outer, T, inner]; a_t = x_{t+1} − 2x_t + x_{t−1} at 1 ≤ t ≤ T−2,
//                term at the centre t = w |a_p − a_t|; the gradient gathers the three centres
//                that read element t (coefficients +1, −2, +1), so no two lanes write one element.
//   mode 4 velocity_l1: the same view; v_t = x_{t+1} − x_t at 0 ≤ t ≤ T−2, term at t = w |v_p −
//   v_t|;
//                the gradient gathers the two differences that read element t (+1 from t − 1, −1
//                from t).
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer P_ { float pr[]; };
layout(std430, binding = 1) readonly buffer T_ { float tg[]; };
layout(std430, binding = 2) readonly buffer W_ { float w[]; };
layout(std430, binding = 3) writeonly buffer Term_ { float term[]; };
layout(std430, binding = 4) buffer G_ { float grad[]; };

layout(push_constant) uniform Push {
  uint n, D, mode, flags, inner, T, S;
  float scale;
}
p;

#define HAS_W 1u
#define HAS_GRAD 2u
#define ACCUMULATE 4u

float sgn(float v) { return v > 0.0 ? 1.0 : (v < 0.0 ? -1.0 : 0.0); }

// a_p − a_t at centre element c (its frame must be in [1, T − 2]).
float accel_err(uint c) {
  const uint s = p.inner;
  const float ap = pr[c + s] - 2.0 * pr[c] + pr[c - s];
  const float at = tg[c + s] - 2.0 * tg[c] + tg[c - s];
  return ap - at;
}

// v_p − v_t at element c (its frame must be in [0, T − 2]).
float velocity_err(uint c) { return (pr[c + p.inner] - pr[c]) - (tg[c + p.inner] - tg[c]); }

void put_grad(uint i, float g) {
  if ((p.flags & HAS_GRAD) == 0u) return;
  grad[i] = (p.flags & ACCUMULATE) != 0u ? grad[i] + g : g;
}

void main() {
  const uint i = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * 256u;
  if (i >= p.n) return;
  const float wi = (p.flags & HAS_W) != 0u ? w[i % p.D] : 1.0;
  if (p.mode == 0u) {
    const float d = pr[i] - tg[i];
    term[i] = wi * d * d;
    put_grad(i, 2.0 * p.scale * wi * d);
  } else if (p.mode == 1u) {
    const float d = pr[i] - tg[i];
    term[i] = wi * abs(d);
    put_grad(i, p.scale * wi * sgn(d));
  } else if (p.mode == 2u) {
    const uint b = i / p.S, s = i % p.S;
    const uint im = b * 2u * p.S + s, il = im + p.S;
    const float mu = pr[im], lv = pr[il], e = exp(lv);
    term[i] = 0.5 * (mu * mu + e - 1.0 - lv);
    put_grad(im, p.scale * mu);
    put_grad(il, p.scale * 0.5 * (e - 1.0));
  } else if (p.mode == 4u) {
    const uint t = (i / p.inner) % p.T;
    term[i] = t + 2u <= p.T ? wi * abs(velocity_err(i)) : 0.0;
    float g = 0.0;
    if (t >= 1u) g += sgn(velocity_err(i - p.inner));
    if (t + 2u <= p.T) g -= sgn(velocity_err(i));
    put_grad(i, p.scale * wi * g);
  } else {
    const uint t = (i / p.inner) % p.T;
    term[i] = (t >= 1u && t + 2u <= p.T) ? wi * abs(accel_err(i)) : 0.0;
    float g = 0.0;
    if (t >= 2u && t <= p.T - 1u) g += sgn(accel_err(i - p.inner));  // centre t − 1
    if (t >= 1u && t + 2u <= p.T) g -= 2.0 * sgn(accel_err(i));      // centre t
    if (t + 3u <= p.T) g += sgn(accel_err(i + p.inner));             // centre t + 1
    put_grad(i, p.scale * wi * g);
  }
}
