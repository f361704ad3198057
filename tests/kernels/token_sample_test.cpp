// SEM codes as tokens (kernels/token_sample.hpp) on both backends: Vulkan chooses the CPU
// reference's codes exactly and copies their rows, over recorded frames, random shapes and
// guard regions; the argmax at temperature 0 and at top_k 1; the draws' frequencies at T = 1 and
// under a top k match the softmax; a top k never draws outside its codes (ties to the lower
// index); the keying rule (seeds, streams and frames change a draw; a batch draws what each
// item draws alone).
#include "kernels/token_sample.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "kernels/philox.hpp"
#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

using test::Guarded;

struct Shape3 {
  int64_t B, N, D;
};
std::string name_of(const Shape3& s, const Context& ctx) {
  return std::to_string(s.B) + "x" + std::to_string(s.N) + "x" + std::to_string(s.D) +
         (ctx.is_cpu() ? " cpu" : " vulkan");
}

std::vector<RngStream> streams(int64_t B, uint64_t seed, uint32_t first) {
  std::vector<RngStream> items;
  for (int64_t b = 0; b < B; ++b) items.push_back({seed, first + uint32_t(b) * 3u});
  return items;
}

// Logits on a grid of quarter steps in [-2, 2] (so ties occur), or spread continuously.
std::vector<float> random_logits(int64_t n, uint32_t seed, bool ties) {
  auto l = test::random_vector(size_t(n), seed, -2.0f, 2.0f);
  if (ties)
    for (float& v : l) v = std::round(v * 4.0f) / 4.0f;
  return l;
}

// One item's choice at a temperature and top k, by the reference.
struct Draw {
  std::vector<float> indices, rows;
};
Draw reference(const std::vector<float>& logits, const std::vector<RngStream>& items,
               const std::vector<float>& table, const Shape3& s, uint32_t frame, float temperature,
               int64_t top_k) {
  Draw d{std::vector<float>(size_t(s.B)), std::vector<float>(size_t(s.B * s.D))};
  const auto keys = philox_key_rows(items);
  token_sample_cpu(logits.data(), keys.data(), table.data(), s.B, s.N, s.D, frame, temperature,
                   top_k, d.indices.data(), d.rows.data());
  return d;
}

// The first largest logit of item b.
int64_t argmax(const std::vector<float>& logits, int64_t N, int64_t b) {
  const float* l = logits.data() + b * N;
  return std::max_element(l, l + N) - l;
}

// Several frames recorded before one submission, into guarded outputs: the same codes as the
// reference, exactly, and their rows of the table; the CPU backend's call is the reference. At
// temperature 0 or top_k 1 the code is the first largest logit, and with a top k the code is
// among the k largest (ties to the lower index).
TEST(TokenSample, VulkanChoosesTheCpusCodesForTheSameKeysAndFrames) {
  Context gpu = Context::vulkan(), cpu = Context::cpu();
  uint32_t seed = 30;
  for (Shape3 s : {Shape3{1, 1, 1},
                   {1, 2, 3},
                   {3, 7, 1},
                   {5, 64, 5},
                   {13, 67, 9},
                   {4, 131, 17},
                   {67, 13, 2},
                   {2, 1031, 3}})
    for (bool ties : {false, true})
      for (float temperature : {0.0f, 0.5f, 1.0f, 1.7f})
        for (int64_t top_k : {int64_t(0), int64_t(1), int64_t(2), int64_t(5), s.N, s.N + 3}) {
          const auto logits = random_logits(s.B * s.N, seed, ties);
          const auto table = test::random_vector(size_t(s.N * s.D), seed + 1);
          const auto items = streams(s.B, 500 + seed, seed * 7u);
          seed += 10;
          const std::vector<uint32_t> frames = {0, 3, 977};
          Tensor l = gpu.from({s.B, s.N}, logits), t = gpu.from({s.N, s.D}, table),
                 keys = philox_keys(gpu, items);
          std::vector<Guarded> indices, rows;
          indices.reserve(frames.size());
          rows.reserve(frames.size());
          for (uint32_t frame : frames) {
            indices.emplace_back(gpu, Shape{s.B});
            rows.emplace_back(gpu, Shape{s.B, s.D});
            token_sample(gpu, l, keys, t, frame, temperature, top_k, indices.back().tensor(),
                         rows.back().tensor());
          }
          for (size_t f = 0; f < frames.size(); ++f) {
            const std::string what =
                name_of(s, gpu) + (ties ? " ties" : "") + " T=" + std::to_string(temperature) +
                " top_k=" + std::to_string(top_k) + " frame " + std::to_string(frames[f]);
            const Draw want = reference(logits, items, table, s, frames[f], temperature, top_k);
            ASSERT_EQ(indices[f].read(), want.indices) << what;
            EXPECT_EQ(rows[f].read(), want.rows) << what;
            Tensor ci = cpu.zeros({s.B}), cr = cpu.zeros({s.B, s.D});
            token_sample(cpu, cpu.from({s.B, s.N}, logits), philox_keys(cpu, items),
                         cpu.from({s.N, s.D}, table), frames[f], temperature, top_k, ci, cr);
            EXPECT_EQ(cpu.read(ci), want.indices) << what;
            EXPECT_EQ(cpu.read(cr), want.rows) << what;
            const int64_t k = top_k == 0 || top_k >= s.N ? s.N : top_k;
            for (int64_t b = 0; b < s.B; ++b) {
              const int64_t code = int64_t(want.indices[size_t(b)]);
              ASSERT_TRUE(code >= 0 && code < s.N) << what;
              for (int64_t d = 0; d < s.D; ++d)
                EXPECT_EQ(want.rows[size_t(b * s.D + d)], table[size_t(code * s.D + d)]) << what;
              if (temperature == 0.0f || k == 1) {
                EXPECT_EQ(code, argmax(logits, s.N, b)) << what << " item " << b;
                continue;
              }
              // codes before `code` in the order (logit descending, index ascending)
              const float* row = logits.data() + b * s.N;
              int64_t rank = 0;
              for (int64_t j = 0; j < s.N; ++j)
                rank += row[j] > row[code] || (row[j] == row[code] && j < code);
              EXPECT_LT(rank, k) << what << " item " << b;
            }
          }
        }
}

// 65600 items: a grid past 65535 workgroups in one dimension, against the reference.
TEST(TokenSample, OnAGridPastOneDimension) {
  Context gpu = Context::vulkan();
  const Shape3 s{65600, 3, 2};
  const auto logits = random_logits(s.B * s.N, 80, false);
  const auto table = test::random_vector(size_t(s.N * s.D), 81);
  const auto items = streams(s.B, 9, 0);
  Guarded indices(gpu, {s.B}), rows(gpu, {s.B, s.D});
  token_sample(gpu, gpu.from({s.B, s.N}, logits), philox_keys(gpu, items),
               gpu.from({s.N, s.D}, table), 5, 1.0f, 0, indices.tensor(), rows.tensor());
  const Draw want = reference(logits, items, table, s, 5, 1.0f, 0);
  EXPECT_EQ(indices.read(), want.indices);
  EXPECT_EQ(rows.read(), want.rows);
}

// One logits row for B = 20000 items of distinct streams: each code's frequency within 5
// standard errors (√(p (1 − p) / B)) of its probability under softmax(l / T) restricted to the
// top k (renormalised), and exactly 0 outside it. The row's 3s tie: top_k 2 keeps codes 1 and 2.
TEST(TokenSample, FrequenciesMatchTheSoftmaxOverTheTopK) {
  const int64_t B = 20000, N = 6;
  const std::vector<float> row = {1.0f, 3.0f, 3.0f, 0.5f, 3.0f, -1.0f};
  std::vector<float> logits;
  for (int64_t b = 0; b < B; ++b) logits.insert(logits.end(), row.begin(), row.end());
  const std::vector<float> table = {0, 1, 2, 3, 4, 5};
  struct Setting {
    float temperature;
    int64_t top_k;
    std::vector<bool> kept;
  };
  const std::vector<Setting> settings = {
      {1.0f, 0, {true, true, true, true, true, true}},
      {2.5f, 4, {true, true, true, false, true, false}},
      {5.0f, 2, {false, true, true, false, false, false}},
  };
  for (Context ctx : {Context::vulkan(), Context::cpu()})
    for (const Setting& set : settings) {
      std::vector<double> p(size_t(N), 0.0);
      double z = 0;
      for (int64_t i = 0; i < N; ++i)
        if (set.kept[size_t(i)])
          z += p[size_t(i)] = std::exp(double(row[size_t(i)]) / set.temperature);
      Tensor indices = ctx.zeros({B}), rows = ctx.zeros({B, 1});
      token_sample(ctx, ctx.from({B, N}, logits), philox_keys(ctx, streams(B, 77, 0)),
                   ctx.from({N, 1}, table), 4, set.temperature, set.top_k, indices, rows);
      const auto got = ctx.read(indices);
      EXPECT_EQ(ctx.read(rows), got);  // table row i is i
      std::vector<double> count(size_t(N), 0.0);
      for (float code : got) count[size_t(code)] += 1;
      for (int64_t i = 0; i < N; ++i) {
        const std::string what =
            std::string(ctx.is_cpu() ? "cpu" : "vulkan") + " T=" + std::to_string(set.temperature) +
            " top_k=" + std::to_string(set.top_k) + " code " + std::to_string(i);
        const double want = p[size_t(i)] / z, freq = count[size_t(i)] / double(B);
        if (!set.kept[size_t(i)]) {
          EXPECT_EQ(count[size_t(i)], 0.0) << what;
          continue;
        }
        EXPECT_NEAR(freq, want, 5 * std::sqrt(want * (1 - want) / double(B))) << what;
      }
    }
}

// Temperature 0 at any top k, and top_k 1 at any temperature: the first largest logit.
TEST(TokenSample, TemperatureZeroAndTopOneChooseTheFirstLargest) {
  const std::vector<float> logits = {0.5f,  2.0f,  -1.0f, 2.0f,  1.9f,  // ties: the lower index
                                     -3.0f, -2.0f, -2.5f, -2.0f, -4.0f};
  const std::vector<float> table = test::random_vector(5 * 3, 3);
  for (Context ctx : {Context::vulkan(), Context::cpu()})
    for (auto [temperature, top_k] : {std::pair{0.0f, int64_t(0)},
                                      {0.0f, int64_t(3)},
                                      {1.0f, int64_t(1)},
                                      {50.0f, int64_t(1)}}) {
      Tensor indices = ctx.zeros({2}), rows = ctx.zeros({2, 3});
      token_sample(ctx, ctx.from({2, 5}, logits), philox_keys(ctx, streams(2, 1, 0)),
                   ctx.from({5, 3}, table), 0, temperature, top_k, indices, rows);
      EXPECT_EQ(ctx.read(indices), (std::vector<float>{1.0f, 1.0f}))
          << (ctx.is_cpu() ? "cpu" : "vulkan") << " T=" << temperature << " top_k=" << top_k;
    }
}

// The same key row and frame give the same code, in a batch or alone; another seed, stream or
// frame another (997 equal logits: a chance match is 1 in 997, and these keys have none).
TEST(TokenSample, SeedsStreamsAndFramesKeyTheDraws) {
  const int64_t N = 997, D = 2;
  const std::vector<float> logits(size_t(N), 0.25f);
  const auto table = test::random_vector(size_t(N * D), 4);
  for (Context ctx : {Context::vulkan(), Context::cpu()}) {
    const auto draw = [&](RngStream item, uint32_t frame) {
      Tensor indices = ctx.zeros({1}), rows = ctx.zeros({1, D});
      token_sample(ctx, ctx.from({1, N}, logits), philox_keys(ctx, {item}), ctx.from({N, D}, table),
                   frame, 1.0f, 0, indices, rows);
      return ctx.read(indices)[0];
    };
    const float base = draw({5, 2}, 10);
    EXPECT_EQ(draw({5, 2}, 10), base);
    EXPECT_NE(draw({6, 2}, 10), base);
    EXPECT_NE(draw({5, 3}, 10), base);
    EXPECT_NE(draw({5, 2}, 11), base);
    // A batch of four streams, its rows in another order than their ids.
    const std::vector<RngStream> items = {{5, 9}, {5, 2}, {8, 2}, {5, 40}};
    const int64_t B = int64_t(items.size());
    std::vector<float> batch_logits;
    for (int64_t b = 0; b < B; ++b)
      batch_logits.insert(batch_logits.end(), logits.begin(), logits.end());
    Tensor indices = ctx.zeros({B}), rows = ctx.zeros({B, D});
    token_sample(ctx, ctx.from({B, N}, batch_logits), philox_keys(ctx, items),
                 ctx.from({N, D}, table), 10, 1.0f, 0, indices, rows);
    const auto all = ctx.read(indices);
    for (int64_t b = 0; b < B; ++b)
      EXPECT_EQ(all[size_t(b)], draw(items[size_t(b)], 10))
          << b << (ctx.is_cpu() ? " cpu" : " vulkan");
  }
}

TEST(TokenSample, RejectsBadShapesAndSettings) {
  for (Context ctx : {Context::cpu(), Context::vulkan()}) {
    const int64_t B = 3, N = 5, D = 2;
    Tensor logits = ctx.zeros({B, N}), keys = philox_keys(ctx, streams(B, 1, 0)),
           table = ctx.zeros({N, D}), indices = ctx.zeros({B}), rows = ctx.zeros({B, D});
    EXPECT_NO_THROW(token_sample(ctx, logits, keys, table, 0, 1.0f, 2, indices, rows));
    Tensor flat = ctx.zeros({B * N}), short_table = ctx.zeros({N - 1, D}),
           few_keys = philox_keys(ctx, streams(B - 1, 1, 0)), short_keys = ctx.zeros({B, 3}),
           few_indices = ctx.zeros({B - 1}), wide_rows = ctx.zeros({B, D + 1}),
           no_codes = ctx.zeros({B, 0}), huge = ctx.zeros({1, 60000});
    EXPECT_THROW(token_sample(ctx, flat, keys, table, 0, 1.0f, 0, indices, rows), Error);
    EXPECT_THROW(token_sample(ctx, logits, keys, short_table, 0, 1.0f, 0, indices, rows), Error);
    EXPECT_THROW(token_sample(ctx, logits, few_keys, table, 0, 1.0f, 0, indices, rows), Error);
    EXPECT_THROW(token_sample(ctx, logits, short_keys, table, 0, 1.0f, 0, indices, rows), Error);
    EXPECT_THROW(token_sample(ctx, logits, keys, table, 0, 1.0f, 0, few_indices, rows), Error);
    EXPECT_THROW(token_sample(ctx, logits, keys, table, 0, 1.0f, 0, indices, wide_rows), Error);
    EXPECT_THROW(token_sample(ctx, no_codes, keys, ctx.zeros({0, D}), 0, 1.0f, 0, indices, rows),
                 Error);
    EXPECT_THROW(token_sample(ctx, logits, keys, table, 0, NAN, 0, indices, rows), Error);
    EXPECT_THROW(token_sample(ctx, logits, keys, table, 0, 1.0f, -1, indices, rows), Error);
    Tensor one_key = philox_keys(ctx, streams(1, 1, 0)), one_index = ctx.zeros({1}),
           one_row = ctx.zeros({1, 1});
    EXPECT_THROW(
        token_sample(ctx, huge, one_key, ctx.zeros({60000, 1}), 0, 1.0f, 0, one_index, one_row),
        Error);
    EXPECT_EQ(test::error_message(
                  [&] { token_sample(ctx, logits, keys, table, 0, -0.5f, 0, indices, rows); }),
              "token_sample: temperature -0.500000 is not >= 0");
  }
}

}  // namespace
}  // namespace casg
