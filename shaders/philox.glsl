// Philox4x32-10 and its float helpers, the device twin of kernels/philox.hpp (the keying rule
// and the helpers' definitions are documented there). Every step is written as on the CPU, so
// the words and the uniforms agree bit for bit and the normals within the accuracy of log,
// sqrt, cos and sin.
#ifndef CASG_PHILOX_GLSL
#define CASG_PHILOX_GLSL

uvec4 philox4x32_10(uvec4 c, uvec2 k) {
  for (int round = 0; round < 10; ++round) {
    if (round > 0) k += uvec2(0x9E3779B9u, 0xBB67AE85u);  // the Weyl sequence
    uint hi0, lo0, hi1, lo1;
    umulExtended(0xD2511F53u, c.x, hi0, lo0);
    umulExtended(0xCD9E8D57u, c.z, hi1, lo1);
    c = uvec4(hi1 ^ c.y ^ k.x, lo1, hi0 ^ c.w ^ k.y, lo0);
  }
  return c;
}

// A keys row (seed_lo, seed_hi, stream, first block): the counter {frame, first + block,
// stream, purpose} and the key {seed_lo, seed_hi}.
uvec4 philox_counter(uvec4 key_row, uint frame, uint block, uint purpose) {
  return uvec4(frame, key_row.w + block, key_row.z, purpose);
}
uvec4 philox_draw(uvec4 key_row, uint frame, uint block, uint purpose) {
  return philox4x32_10(philox_counter(key_row, frame, block, purpose), key_row.xy);
}

// (0, 1): the top 23 bits, centred in their step; exact in float.
float philox_uniform(uint x) { return (float(x >> 9u) + 0.5) * (1.0 / 8388608.0); }

// ln u, accurate relative to its value near u = 1 too (the series of kernels/philox.cpp).
float philox_log_uniform(float u) {
  if (u < 0.5) return log(u);
  const float v = 1.0 - u, s = v / (2.0 - v), t = s * s;
  float series = 1.0 / 15.0;
  series = series * t + 1.0 / 13.0;
  series = series * t + 1.0 / 11.0;
  series = series * t + 1.0 / 9.0;
  series = series * t + 1.0 / 7.0;
  series = series * t + 1.0 / 5.0;
  series = series * t + 1.0 / 3.0;
  series = series * t + 1.0;
  return -2.0 * s * series;
}

// Two N(0, 1) by Box–Muller, θ in (−π, π).
vec2 philox_box_muller(uint a, uint b) {
  const float r = sqrt(-2.0 * philox_log_uniform(philox_uniform(a)));
  const float theta = 3.14159265358979 * (2.0 * philox_uniform(b) - 1.0);
  return vec2(r * cos(theta), r * sin(theta));
}

// The four normals of one block of words.
vec4 philox_normals(uvec4 w) {
  return vec4(philox_box_muller(w.x, w.y), philox_box_muller(w.z, w.w));
}

#endif
