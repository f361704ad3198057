#include "kernels/philox.hpp"

#include <algorithm>
#include <bit>
#include <cmath>

#include "core/error.hpp"
#include "runtime/kernel.hpp"

namespace casg {
namespace {

// Random123's constants: the round multipliers and the Weyl sequence that bumps the key.
constexpr uint32_t kMul0 = 0xD2511F53u, kMul1 = 0xCD9E8D57u;
constexpr uint32_t kWeyl0 = 0x9E3779B9u, kWeyl1 = 0xBB67AE85u;

struct PhiloxPush {
  uint32_t B, S, frame, purpose, draw;
};

}  // namespace

PhiloxCounter philox4x32_10(PhiloxCounter c, PhiloxKey k) {
  for (int round = 0; round < 10; ++round) {
    if (round > 0) {
      k[0] += kWeyl0;
      k[1] += kWeyl1;
    }
    const uint64_t p0 = uint64_t(kMul0) * c[0], p1 = uint64_t(kMul1) * c[2];
    c = {uint32_t(p1 >> 32) ^ c[1] ^ k[0], uint32_t(p1), uint32_t(p0 >> 32) ^ c[3] ^ k[1],
         uint32_t(p0)};
  }
  return c;
}

float philox_uniform(uint32_t x) {
  // Both steps are exact in float (a 24-bit value, then a power of two), so the device agrees.
  return (float(x >> 9) + 0.5f) * (1.0f / 8388608.0f);
}

// ln u for a uniform u. Near 1 a device's log has only absolute accuracy (Vulkan allows 2⁻²¹
// inside [0.5, 2]), and Box–Muller's r = sqrt(−2 ln u) would lose its relative accuracy as
// ln u → 0. So above ½, with v = 1 − u (exact): ln(1 − v) = −2 atanh(s), s = v / (2 − v) ≤ ⅓,
// by its series to s¹⁵ (the rest below 1e-8 relative); below ½ the library log, accurate there.
float philox_log_uniform(float u) {
  if (u < 0.5f) return std::log(u);
  const float v = 1.0f - u, s = v / (2.0f - v), t = s * s;
  float series = 1.0f / 15.0f;
  for (float odd : {13.0f, 11.0f, 9.0f, 7.0f, 5.0f, 3.0f, 1.0f}) series = series * t + 1.0f / odd;
  return -2.0f * s * series;
}

std::array<float, 2> philox_box_muller(uint32_t a, uint32_t b) {
  constexpr float kPi = 3.14159265358979f;
  const float r = std::sqrt(-2.0f * philox_log_uniform(philox_uniform(a)));
  const float theta = kPi * (2.0f * philox_uniform(b) - 1.0f);
  return {r * std::cos(theta), r * std::sin(theta)};
}

std::vector<float> philox_key_rows(const std::vector<RngStream>& items) {
  std::vector<float> rows;
  rows.reserve(items.size() * kPhiloxKeyWords);
  for (const RngStream& item : items)
    for (uint32_t w : {uint32_t(item.seed), uint32_t(item.seed >> 32), item.stream, 0u})
      rows.push_back(std::bit_cast<float>(w));
  return rows;
}

Tensor philox_keys(Context& ctx, const std::vector<RngStream>& items) {
  return ctx.from({int64_t(items.size()), kPhiloxKeyWords}, philox_key_rows(items));
}

PhiloxKeyRow philox_key_row(const float* keys, int64_t item) {
  PhiloxKeyRow row;
  for (int64_t w = 0; w < kPhiloxKeyWords; ++w)
    row[size_t(w)] = std::bit_cast<uint32_t>(keys[item * kPhiloxKeyWords + w]);
  return row;
}

PhiloxCounter philox_draw(const PhiloxKeyRow& row, uint32_t frame, uint32_t block,
                          RngPurpose purpose) {
  return philox4x32_10({frame, row[3] + block, row[2], static_cast<uint32_t>(purpose)},
                       {row[0], row[1]});
}

std::array<float, 4> philox_normals(const PhiloxCounter& words) {
  const auto z01 = philox_box_muller(words[0], words[1]),
             z23 = philox_box_muller(words[2], words[3]);
  return {z01[0], z01[1], z23[0], z23[1]};
}

void philox_fill_cpu(const float* keys, int64_t B, int64_t S, uint32_t frame, RngPurpose purpose,
                     PhiloxDraw draw, float* out) {
  for (int64_t b = 0; b < B; ++b) {
    const PhiloxKeyRow row = philox_key_row(keys, b);
    for (int64_t s0 = 0; s0 < S; s0 += 4) {
      const PhiloxCounter words = philox_draw(row, frame, uint32_t(s0 / 4), purpose);
      const std::array<float, 4> normals =
          draw == PhiloxDraw::normals ? philox_normals(words) : std::array<float, 4>{};
      for (int64_t i = 0; i < 4 && s0 + i < S; ++i) {
        float& o = out[b * S + s0 + i];
        if (draw == PhiloxDraw::words)
          o = std::bit_cast<float>(words[i]);
        else if (draw == PhiloxDraw::uniforms)
          o = philox_uniform(words[i]);
        else
          o = normals[i];
      }
    }
  }
}

void philox_fill(Context& ctx, const Tensor& keys, uint32_t frame, RngPurpose purpose,
                 PhiloxDraw draw, Tensor& out) {
  check(out.rank() == 2, "philox_fill: out " + shape_str(out.shape()) + " is not [B, S]");
  const int64_t B = out.dim(0), S = out.dim(1);
  expect_shape("philox_fill", "keys", keys, {B, kPhiloxKeyWords});
  if (ctx.is_cpu()) return philox_fill_cpu(keys.data(), B, S, frame, purpose, draw, out.data());
  check(out.numel() <= INT32_MAX, "philox_fill: tensor too large");
  // One lane per block of 4 words.
  const int64_t blocks = B * ((S + 3) / 4);
  if (blocks == 0) return;
  const uint32_t groups = static_cast<uint32_t>((blocks + 63) / 64);
  const uint32_t gx = std::min<uint32_t>(groups, 65535), gy = (groups + gx - 1) / gx;
  ctx.sequence().dispatch(ctx.device().kernel("philox"),
                          {vk::in(keys.buffer()), vk::out(out.buffer())},
                          PhiloxPush{uint32_t(B), uint32_t(S), frame,
                                     static_cast<uint32_t>(purpose), static_cast<uint32_t>(draw)},
                          {gx, gy, 1}, {100.0 * blocks, 4.0 * out.numel() + 16.0 * B});
}

}  // namespace casg
