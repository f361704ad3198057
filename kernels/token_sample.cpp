#include "kernels/token_sample.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "kernels/philox.hpp"
#include "runtime/kernel.hpp"

namespace casg {
namespace {

struct TokenSamplePush {
  uint32_t B, N, D, frame;
  float temperature;
  uint32_t top_k, purpose;
};

// Codes in chunk j of N: [j·c, min(N, (j + 1)·c)), c = ⌈N / kTokenChunks⌉ (some chunks empty
// when N < kTokenChunks).
int64_t chunk_size(int64_t N) { return (N + kTokenChunks - 1) / kTokenChunks; }

// top_k 0 or past N means every code.
int64_t effective_top_k(int64_t top_k, int64_t N) { return top_k == 0 || top_k >= N ? N : top_k; }

// Lane 0's loop trips in the shader, the most of any lane (its chunk's max, the top k's 8 radix
// rounds of 16 digits and tie count, and weights; its passes over the chunks and one chunk's
// codes, the fallback's over all codes; the copy): lavapipe ends an invocation's loops after
// 65535 in all (docs/RUNTIME.md).
int64_t lane_trips(int64_t N, int64_t D) {
  return chunk_size(N) * 12 + 4 * kTokenChunks + 8 * 16 + 2 + N +
         (D + kTokenChunks - 1) / kTokenChunks;
}

void check_args(const Tensor& logits, const Tensor& keys, const Tensor& table, float temperature,
                int64_t top_k, const Tensor& indices, const Tensor& rows) {
  check(logits.rank() == 2 && table.rank() == 2, [&] {
    return "token_sample: logits " + shape_str(logits.shape()) + " and table " +
           shape_str(table.shape()) + " must be [B, N] and [N, D]";
  });
  const int64_t B = logits.dim(0), N = logits.dim(1), D = table.dim(1);
  check(N >= 1, "token_sample: the codebook has no codes");
  expect_shape("token_sample", "table", table, {N, D});
  expect_shape("token_sample", "keys", keys, {B, kPhiloxKeyWords});
  expect_shape("token_sample", "indices", indices, {B});
  expect_shape("token_sample", "rows", rows, {B, D});
  check(temperature >= 0.0f && std::isfinite(temperature), [&] {
    return "token_sample: temperature " + std::to_string(temperature) + " is not >= 0";
  });
  check(top_k >= 0,
        [&] { return "token_sample: top_k " + std::to_string(top_k) + " is negative"; });
  check(lane_trips(N, D) < 65535, [&] {
    return "token_sample: N = " + std::to_string(N) + " codes of D = " + std::to_string(D) +
           ": too many for one workgroup's loops";
  });
  check(logits.numel() <= INT32_MAX && table.numel() <= INT32_MAX && rows.numel() <= INT32_MAX,
        "token_sample: tensor too large");
}

// The code of rank k − 1 in the order (logit descending, index ascending): the top k are the
// codes up to it in that order.
int64_t kth_code(const float* l, int64_t N, int64_t k) {
  std::vector<int64_t> order(static_cast<size_t>(N));
  std::iota(order.begin(), order.end(), 0);
  std::nth_element(order.begin(), order.begin() + (k - 1), order.end(),
                   [&](int64_t a, int64_t b) { return l[a] > l[b] || (l[a] == l[b] && a < b); });
  return order[size_t(k - 1)];
}

// Item's code at temperature T > 0 among the top k, in the shader's float operations
// (kernels/token_sample.hpp).
int64_t draw_code(const float* l, int64_t N, int64_t best, float temperature, int64_t k, float u) {
  const int64_t kth = k < N ? kth_code(l, N, k) : -1;
  const float m = l[best];
  const auto weight = [&](int64_t i) {
    const bool kept = kth < 0 || l[i] > l[kth] || (l[i] == l[kth] && i <= kth);
    return kept ? std::exp((l[i] - m) / temperature) : 0.0f;
  };
  const int64_t c = chunk_size(N);
  std::vector<float> partial(size_t(kTokenChunks), 0.0f);
  for (int64_t j = 0; j < kTokenChunks; ++j)
    for (int64_t i = std::min(N, j * c); i < std::min(N, (j + 1) * c); ++i)
      partial[size_t(j)] += weight(i);
  float total = 0;
  for (float s : partial) total += s;
  const float target = u * total;
  float running = 0;
  for (int64_t j = 0; j < kTokenChunks; ++j) {
    if (!(running + partial[size_t(j)] > target)) {
      running += partial[size_t(j)];
      continue;
    }
    int64_t last = -1;  // the chunk's last code of positive weight, should rounding not pass
    for (int64_t i = std::min(N, j * c); i < std::min(N, (j + 1) * c); ++i) {
      const float w = weight(i);
      running += w;
      if (running > target) return i;
      if (w > 0.0f) last = i;
    }
    return last;
  }
  for (int64_t i = N - 1; i > 0; --i)  // u · total rounded to the total: the last kept code
    if (weight(i) > 0.0f) return i;
  return 0;
}

}  // namespace

void token_sample_cpu(const float* logits, const float* keys, const float* table, int64_t B,
                      int64_t N, int64_t D, uint32_t frame, float temperature, int64_t top_k,
                      float* indices, float* rows) {
  const int64_t k = effective_top_k(top_k, N);
  for (int64_t b = 0; b < B; ++b) {
    const float* l = logits + b * N;
    const int64_t best = std::max_element(l, l + N) - l;
    int64_t code = best;
    if (temperature != 0.0f && k > 1) {
      const PhiloxKeyRow row = philox_key_row(keys, b);
      const float u = philox_uniform(philox_draw(row, frame, 0, RngPurpose::token)[0]);
      code = draw_code(l, N, best, temperature, k, u);
    }
    indices[b] = float(code);
    std::copy(table + code * D, table + (code + 1) * D, rows + b * D);
  }
}

void token_sample(Context& ctx, const Tensor& logits, const Tensor& keys, const Tensor& table,
                  uint32_t frame, float temperature, int64_t top_k, Tensor& indices, Tensor& rows) {
  check_args(logits, keys, table, temperature, top_k, indices, rows);
  const int64_t B = logits.dim(0), N = logits.dim(1), D = table.dim(1);
  if (ctx.is_cpu())
    return token_sample_cpu(logits.data(), keys.data(), table.data(), B, N, D, frame, temperature,
                            top_k, indices.data(), rows.data());
  if (B == 0) return;
  const TokenSamplePush p{uint32_t(B),
                          uint32_t(N),
                          uint32_t(D),
                          frame,
                          temperature,
                          uint32_t(effective_top_k(top_k, N)),
                          static_cast<uint32_t>(RngPurpose::token)};
  // One workgroup of kTokenChunks lanes per item, a lane per chunk of codes.
  const uint32_t gx = static_cast<uint32_t>(std::min<int64_t>(B, 65535));
  const double select = p.top_k < N ? 24.0 * double(N) : 0.0;  // 8 rounds of a key and a test
  ctx.sequence().dispatch(
      ctx.device().kernel("token_sample"),
      {vk::in(logits.buffer()), vk::in(keys.buffer()), vk::in(table.buffer()),
       vk::out(indices.buffer()), vk::out(rows.buffer())},
      p, {gx, static_cast<uint32_t>((B + gx - 1) / gx), 1},
      {double(B) * (select + 4.0 * N + 250.0), 4.0 * (double(B) * (N + 2.0 * D + 5.0))});
}

}  // namespace casg
