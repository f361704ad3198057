// The mixture-density head's row layout (kernels/mdn.hpp): [K logits | K·D means | K·D raw
// log-sigmas], and the clamp that floors and caps log σ.
#ifndef CASG_MDN_GLSL
#define CASG_MDN_GLSL

uint mdn_width(uint K, uint D) { return K * (1u + 2u * D); }
uint mdn_mean_at(uint K, uint D, uint k, uint d) { return K + k * D + d; }
uint mdn_raw_at(uint K, uint D, uint k, uint d) { return K + K * D + k * D + d; }
float mdn_log_sigma(float raw, float lo, float hi) { return clamp(raw, lo, hi); }

#endif
