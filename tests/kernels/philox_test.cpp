// Philox4x32-10 (kernels/philox.hpp, shaders/philox.glsl): Random123's known answers on both
// backends, philox_fill's words, uniforms and normals on Vulkan against the CPU twin on random
// shapes with guard regions, the helpers' ranges and statistics, and the keying rule (a batch
// of streams draws what each stream draws alone; seed, stream, frame and purpose each change
// the numbers).
#include "kernels/philox.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <string>
#include <tuple>
#include <vector>

#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

using test::Guarded;

struct KnownAnswer {
  PhiloxCounter counter;
  PhiloxKey key;
  PhiloxCounter want;
};

// Random123 (DEShawResearch/random123), tests/kat_vectors, its three "philox4x32 10" lines:
// counter, key, output.
const KnownAnswer kKnownAnswers[] = {
    {{0, 0, 0, 0}, {0, 0}, {0x6627e8d5, 0xe169c58d, 0xbc57ac4c, 0x9b00dbd8}},
    {{0xffffffff, 0xffffffff, 0xffffffff, 0xffffffff},
     {0xffffffff, 0xffffffff},
     {0x408f276d, 0x41c83b0e, 0xa20bc7c6, 0x6d5451fd}},
    {{0x243f6a88, 0x85a308d3, 0x13198a2e, 0x03707344},
     {0xa4093822, 0x299f31d0},
     {0xd16cfe09, 0x94fdcceb, 0x5001e420, 0x24126ea1}},
};

// A keys row of raw words (seed_lo, seed_hi, stream, first block) as the float storage holds it.
std::vector<float> key_row(uint32_t seed_lo, uint32_t seed_hi, uint32_t stream, uint32_t first) {
  return {std::bit_cast<float>(seed_lo), std::bit_cast<float>(seed_hi),
          std::bit_cast<float>(stream), std::bit_cast<float>(first)};
}

std::vector<uint32_t> as_words(const std::vector<float>& v) {
  std::vector<uint32_t> w(v.size());
  for (size_t i = 0; i < v.size(); ++i) w[i] = std::bit_cast<uint32_t>(v[i]);
  return w;
}

TEST(Philox, KnownAnswersOnTheCpu) {
  for (const KnownAnswer& k : kKnownAnswers) EXPECT_EQ(philox4x32_10(k.counter, k.key), k.want);
}

// The counter {frame, first block + 0, stream, purpose} reaches every known answer's counter.
TEST(Philox, KnownAnswersOnBothBackends) {
  for (Context ctx : {Context::vulkan(), Context::cpu()})
    for (const KnownAnswer& k : kKnownAnswers) {
      Tensor keys = ctx.from({1, 4}, key_row(k.key[0], k.key[1], k.counter[2], k.counter[1]));
      Guarded out(ctx, {1, 4});
      philox_fill(ctx, keys, k.counter[0], static_cast<RngPurpose>(k.counter[3]), PhiloxDraw::words,
                  out.tensor());
      const auto got = as_words(out.read());
      EXPECT_EQ(got, std::vector<uint32_t>(k.want.begin(), k.want.end()))
          << (ctx.is_cpu() ? "cpu" : "vulkan");
    }
}

TEST(Philox, UniformsLieStrictlyInsideZeroOne) {
  EXPECT_EQ(philox_uniform(0u), 0.5f / 8388608.0f);
  EXPECT_EQ(philox_uniform(0xffffffffu), 1.0f - 0.5f / 8388608.0f);
  EXPECT_LT(philox_uniform(0xffffffffu), 1.0f);
  EXPECT_EQ(philox_uniform(0x80000000u), 0.5f + 0.5f / 8388608.0f);
  // Box–Muller at the extreme words stays finite: r ≤ sqrt(−2 ln 2⁻²⁴) ≈ 5.77.
  for (uint32_t a : {0u, 1u, 0xffffffffu})
    for (uint32_t b : {0u, 0x7fffffffu, 0xffffffffu}) {
      const auto z = philox_box_muller(a, b);
      EXPECT_TRUE(std::isfinite(z[0]) && std::isfinite(z[1])) << a << " " << b;
      EXPECT_LE(std::hypot(z[0], z[1]), 5.8f);
    }
}

// ln u relative to log in double at every 97th of the 2²³ uniforms and at both ends: within
// 4 float ulps, also as u → 1 where r = sqrt(−2 ln u) needs it.
TEST(Philox, LogUniformIsAccurateUpToOne) {
  std::vector<uint32_t> tops;  // the 23 bits a uniform keeps
  for (uint32_t m = 0; m < (1u << 23); m += 97) tops.push_back(m);
  tops.push_back((1u << 23) - 1);
  double worst = 0;
  for (uint32_t m : tops) {
    const float u = philox_uniform(m << 9);
    const double want = std::log(double(u));
    worst = std::max(worst, std::abs(philox_log_uniform(u) - want) / std::abs(want));
  }
  EXPECT_LT(worst, 4.8e-7);
}

// Vulkan against the CPU twin: words and uniforms bit for bit, normals within 1.5e-6 (the
// device's log, sqrt, cos and sin are not the host's; lavapipe's worst is 4.8e-7).
TEST(Philox, FillMatchesTheCpuOnRandomShapes) {
  Context gpu = Context::vulkan(), cpu = Context::cpu();
  uint32_t seed = 7;
  for (auto [B, S] :
       {std::tuple<int64_t, int64_t>{1, 1}, {1, 3}, {2, 4}, {3, 13}, {5, 67}, {17, 255}, {1, 257}})
    for (PhiloxDraw draw : {PhiloxDraw::words, PhiloxDraw::uniforms, PhiloxDraw::normals}) {
      std::vector<RngStream> items;
      for (int64_t b = 0; b < B; ++b)
        items.push_back({(uint64_t(seed) << 32) ^ (seed * 2654435761u), seed * 7u + uint32_t(b)});
      ++seed;
      const uint32_t frame = seed * 31u;
      const std::string what = std::to_string(B) + "x" + std::to_string(S) + " draw " +
                               std::to_string(static_cast<int>(draw));
      std::vector<float> want(size_t(B * S));
      const auto rows = philox_key_rows(items);
      philox_fill_cpu(rows.data(), B, S, frame, RngPurpose::noise, draw, want.data());
      Guarded out(gpu, {B, S});
      philox_fill(gpu, philox_keys(gpu, items), frame, RngPurpose::noise, draw, out.tensor());
      const auto got = out.read();
      if (draw == PhiloxDraw::normals) {
        test::expect_close(got, want, 1e-6, what);
        for (size_t i = 0; i < got.size(); ++i) EXPECT_NEAR(got[i], want[i], 1.5e-6) << what;
      } else {
        EXPECT_EQ(as_words(got), as_words(want)) << what;
      }
      Tensor on_cpu = cpu.zeros({B, S});
      philox_fill(cpu, philox_keys(cpu, items), frame, RngPurpose::noise, draw, on_cpu);
      EXPECT_EQ(as_words(cpu.read(on_cpu)), as_words(want)) << what << " cpu";
    }
}

// 2¹⁸ normals: mean 0 and variance 1 within 5 standard errors (1/√n and √(2/n)), the pair of a
// Box–Muller draw uncorrelated, and the uniforms' mean ½ within 5 · √(1/12n).
TEST(Philox, NormalsAndUniformsHaveTheirMoments) {
  Context cpu = Context::cpu();
  const int64_t B = 64, S = 4096;
  const double n = double(B * S);
  std::vector<RngStream> items;
  for (uint32_t b = 0; b < B; ++b) items.push_back({12345, b});
  Tensor keys = philox_keys(cpu, items), normals = cpu.zeros({B, S}), uniforms = cpu.zeros({B, S});
  philox_fill(cpu, keys, 3, RngPurpose::noise, PhiloxDraw::normals, normals);
  philox_fill(cpu, keys, 3, RngPurpose::noise, PhiloxDraw::uniforms, uniforms);
  const float* z = normals.data();
  double sum = 0, sq = 0, pair = 0, usum = 0;
  for (int64_t i = 0; i < B * S; ++i) {
    sum += z[i];
    sq += double(z[i]) * z[i];
    usum += uniforms.data()[i];
  }
  for (int64_t i = 0; i < B * S; i += 2) pair += double(z[i]) * z[i + 1];
  const double mean = sum / n, var = sq / n - mean * mean;
  EXPECT_LT(std::abs(mean), 5.0 / std::sqrt(n));
  EXPECT_LT(std::abs(var - 1.0), 5.0 * std::sqrt(2.0 / n));
  EXPECT_LT(std::abs(pair / (n / 2)), 5.0 / std::sqrt(n / 2));
  EXPECT_LT(std::abs(usum / n - 0.5), 5.0 * std::sqrt(1.0 / (12.0 * n)));
}

// What an item draws depends on its own key row, not on the batch around it; and each of
// seed, stream, frame and purpose changes every block.
TEST(Philox, BatchDrawsWhatEachStreamDrawsAlone) {
  Context gpu = Context::vulkan();
  const int64_t S = 11;
  const std::vector<RngStream> items = {{99, 4}, {99, 0}, {7, 4}, {99, 123456}};
  Tensor batch = gpu.zeros({4, S});
  philox_fill(gpu, philox_keys(gpu, items), 5, RngPurpose::noise, PhiloxDraw::normals, batch);
  const auto all = gpu.read(batch);
  for (size_t b = 0; b < items.size(); ++b) {
    Tensor alone = gpu.zeros({1, S});
    philox_fill(gpu, philox_keys(gpu, {items[b]}), 5, RngPurpose::noise, PhiloxDraw::normals,
                alone);
    const auto one = gpu.read(alone);
    for (int64_t s = 0; s < S; ++s) EXPECT_EQ(one[size_t(s)], all[b * S + s]) << b << " " << s;
  }
  const auto draw = [&](RngStream item, uint32_t frame, RngPurpose purpose) {
    Tensor out = gpu.zeros({1, S});
    philox_fill(gpu, philox_keys(gpu, {item}), frame, purpose, PhiloxDraw::words, out);
    return as_words(gpu.read(out));
  };
  const auto base = draw({99, 4}, 5, RngPurpose::noise);
  EXPECT_EQ(draw({99, 4}, 5, RngPurpose::noise), base);
  const std::vector<std::vector<uint32_t>> others = {
      draw({100, 4}, 5, RngPurpose::noise), draw({99ull | (1ull << 32), 4}, 5, RngPurpose::noise),
      draw({99, 5}, 5, RngPurpose::noise), draw({99, 4}, 6, RngPurpose::noise),
      draw({99, 4}, 5, RngPurpose::mdn_normal)};
  for (size_t o = 0; o < others.size(); ++o)
    for (int64_t s = 0; s < S; ++s)
      EXPECT_NE(others[o][size_t(s)], base[size_t(s)]) << o << " " << s;
}

TEST(Philox, RejectsBadShapes) {
  for (Context ctx : {Context::cpu(), Context::vulkan()}) {
    Tensor keys = philox_keys(ctx, {{1, 0}, {1, 1}}), out = ctx.zeros({2, 5});
    EXPECT_NO_THROW(philox_fill(ctx, keys, 0, RngPurpose::noise, PhiloxDraw::normals, out));
    Tensor flat = ctx.zeros({10}), three = ctx.zeros({3, 5}), narrow_keys = ctx.zeros({2, 3});
    EXPECT_THROW(philox_fill(ctx, keys, 0, RngPurpose::noise, PhiloxDraw::normals, flat), Error);
    EXPECT_THROW(philox_fill(ctx, keys, 0, RngPurpose::noise, PhiloxDraw::normals, three), Error);
    EXPECT_THROW(philox_fill(ctx, narrow_keys, 0, RngPurpose::noise, PhiloxDraw::normals, out),
                 Error);
  }
}

}  // namespace
}  // namespace casg
