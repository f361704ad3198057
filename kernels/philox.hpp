#pragma once
// A counter-based random number generator: Philox4x32-10 (Salmon et al., "Parallel random
// numbers: as easy as 1, 2, 3", SC 2011), the CPU twin of shaders/philox.glsl. A draw is a pure
// function of (counter, key), so a sample does not depend on which lane, batch slot or backend
// computes it: the same item gives the same numbers alone or in a batch, on the CPU or on Vulkan.
//
// Keying, one rule for every op that samples:
//   key     = the 64-bit seed (two u32: low, high)
//   counter = {frame, block, stream, purpose}
// `stream` is an item's own stream id (not its position in a batch), `block` counts the blocks
// of 4 words one item draws in one frame (plus the item's first block, 0 unless it draws from
// several places), `purpose` keeps the draws of different ops apart (RngPurpose).
//
// The helpers turn words into floats the same way on both sides: uniforms exactly (only exact
// float operations), standard normals by Box–Muller within the accuracy of log, sqrt and cos/sin
// (about 1e-6; the device's transcendentals are not bit-exact).
#include <array>
#include <cstdint>
#include <vector>

#include "kernels/context.hpp"

namespace casg {

using PhiloxCounter = std::array<uint32_t, 4>;
using PhiloxKey = std::array<uint32_t, 2>;

PhiloxCounter philox4x32_10(PhiloxCounter counter, PhiloxKey key);

// (0, 1), never 0 or 1: the top 23 bits of x, centred in their step ((m + ½) · 2⁻²³).
float philox_uniform(uint32_t x);

// ln u with a relative error of a few float ulps on every device (see philox.cpp).
float philox_log_uniform(float u);

// Two independent N(0, 1) from two words: r = sqrt(−2 ln u(a)), θ = π (2 u(b) − 1) (θ in
// (−π, π), where the device's cos and sin are accurate), {r cos θ, r sin θ}.
std::array<float, 2> philox_box_muller(uint32_t a, uint32_t b);

// The counter's last word: which op draws. Each op draws with its own, so two ops never share
// numbers in one frame.
enum class RngPurpose : uint32_t { mdn_component = 0, mdn_normal = 1, noise = 2, token = 3 };

// One item's random stream: the run's seed and the item's stream id.
struct RngStream {
  uint64_t seed = 0;
  uint32_t stream = 0;
};

// Columns of a keys tensor [B, 4]: per item seed_lo, seed_hi, stream, first block, as u32 bit
// patterns in the float storage (ops read them as words, never as floats).
constexpr int64_t kPhiloxKeyWords = 4;

// keys [B, 4] for the items (first block 0) on ctx's backend.
Tensor philox_keys(Context& ctx, const std::vector<RngStream>& items);
// The same rows on the host: the words as they are stored.
std::vector<float> philox_key_rows(const std::vector<RngStream>& items);

// Item `item`'s row of a keys tensor's host storage, as words.
using PhiloxKeyRow = std::array<uint32_t, kPhiloxKeyWords>;
PhiloxKeyRow philox_key_row(const float* keys, int64_t item);

// The 4 words of `block` in `frame` for an item: Philox of the counter {frame, first block +
// block, stream, purpose} under the key {seed_lo, seed_hi}.
PhiloxCounter philox_draw(const PhiloxKeyRow& row, uint32_t frame, uint32_t block,
                          RngPurpose purpose);

// The four normals of one block's words: Box–Muller of words (0, 1) and (2, 3).
std::array<float, 4> philox_normals(const PhiloxCounter& words);

// What philox_fill writes for each word.
enum class PhiloxDraw : uint32_t {
  words = 0,     // the word's bit pattern (read it back with std::bit_cast<uint32_t>)
  uniforms = 1,  // philox_uniform(word)
  normals = 2,   // philox_box_muller of the pair of words (0, 1) or (2, 3)
};

// out [B, S]: element (b, s) from word s % 4 of block s / 4 of item b's counter for `frame`
// and `purpose`: device-side noise (e.g. a sampled style code's ε) that a batch draws per item.
void philox_fill(Context& ctx, const Tensor& keys, uint32_t frame, RngPurpose purpose,
                 PhiloxDraw draw, Tensor& out);

void philox_fill_cpu(const float* keys, int64_t B, int64_t S, uint32_t frame, RngPurpose purpose,
                     PhiloxDraw draw, float* out);

}  // namespace casg
