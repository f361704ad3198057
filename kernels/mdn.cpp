#include "kernels/mdn.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "kernels/parallel.hpp"
#include "kernels/philox.hpp"
#include "kernels/reduce.hpp"
#include "runtime/kernel.hpp"

namespace casg {
namespace {

// One push block for the three passes of shaders/mdn_nll.comp.
struct MdnNllPush {
  uint32_t N, K, D;
  float log_sigma_min, log_sigma_max, scale;
};

struct MdnSamplePush {
  uint32_t B, K, D, frame;
  float log_sigma_min, log_sigma_max, temperature;
  uint32_t component_purpose, normal_purpose;
};

constexpr double kHalfLog2Pi = 0.91893853320467274178;

// `count` workgroups in a 2D grid (a dimension holds at most 65535).
vk::Groups groups_of(int64_t count) {
  const uint32_t gx = static_cast<uint32_t>(std::min<int64_t>(count, 65535));
  return {gx, static_cast<uint32_t>((count + gx - 1) / gx), 1};
}

// K and D of a head [rows, W] whose targets or samples are [rows, D].
void check_head(const char* op, const Tensor& head, const Tensor& per_dim, int64_t K) {
  check(per_dim.rank() == 2,
        [&] { return std::string(op) + ": " + shape_str(per_dim.shape()) + " is not [N, D]"; });
  check(K >= 1, [&] { return std::string(op) + ": K = " + std::to_string(K) + " components"; });
  const int64_t N = per_dim.dim(0), D = per_dim.dim(1);
  expect_shape(op, "head", head, {N, mdn_head_width(K, D)});
  // A lane's loops run at most 3K + D iterations (lavapipe ends a lane's loops at 65535,
  // RUNTIME.md).
  check(3 * K + D < 65535, [&] {
    return std::string(op) + ": K = " + std::to_string(K) + ", D = " + std::to_string(D) +
           ": 3K + D must stay below 65535";
  });
  check(head.numel() <= INT32_MAX, [&] { return std::string(op) + ": tensor too large"; });
}

void check_limits(const char* op, const MdnLimits& limits) {
  check(limits.log_sigma_min <= limits.log_sigma_max, [&] {
    return std::string(op) + ": log_sigma_min " + std::to_string(limits.log_sigma_min) +
           " is above log_sigma_max " + std::to_string(limits.log_sigma_max);
  });
}

float clamp_log_sigma(float raw, const MdnLimits& limits) {
  return std::clamp(raw, limits.log_sigma_min, limits.log_sigma_max);
}

// log Σ exp(v_i), from the maximum.
double log_sum_exp(const double* v, int64_t n) {
  const double m = *std::max_element(v, v + n);
  double s = 0;
  for (int64_t i = 0; i < n; ++i) s += std::exp(v[i] - m);
  return m + std::log(s);
}

// Row n's −log p, and with dhead its gradient times scale added to dhead's row.
double nll_row(const float* h, const float* x, int64_t K, int64_t D, const MdnLimits& limits,
               float scale, float* dh) {
  std::vector<double> logits(h, h + K), a(size_t(K), 0.0);
  const double lse_logits = log_sum_exp(logits.data(), K);
  for (int64_t k = 0; k < K; ++k) {
    double s = logits[k] - lse_logits;
    for (int64_t d = 0; d < D; ++d) {
      const double mu = h[K + k * D + d], ls = clamp_log_sigma(h[K + K * D + k * D + d], limits);
      const double z = (x[d] - mu) * std::exp(-ls);
      s -= 0.5 * z * z + ls + kHalfLog2Pi;
    }
    a[k] = s;
  }
  const double log_p = log_sum_exp(a.data(), K);
  if (!dh) return -log_p;
  for (int64_t k = 0; k < K; ++k) {
    const double r = std::exp(a[k] - log_p), pi = std::exp(logits[k] - lse_logits);
    dh[k] += float(scale * (pi - r));
    for (int64_t d = 0; d < D; ++d) {
      const int64_t im = K + k * D + d, is = K + K * D + k * D + d;
      const float raw = h[is];
      const double inv_sigma = std::exp(-double(clamp_log_sigma(raw, limits)));
      const double z = (x[d] - double(h[im])) * inv_sigma;
      dh[im] += float(-scale * r * z * inv_sigma);
      if (raw >= limits.log_sigma_min && raw <= limits.log_sigma_max)
        dh[is] += float(scale * r * (1.0 - z * z));
    }
  }
  return -log_p;
}

// Item b's component at temperature T > 0: the first whose running sum of exp((l − max) / T)
// passes u · total (the last, should rounding leave u · total at the total). Float arithmetic
// in the shader's order, so both backends choose alike but where u falls within rounding of a
// boundary.
int64_t draw_component(const float* logits, int64_t K, float temperature, float u) {
  const float m = *std::max_element(logits, logits + K);
  float total = 0;
  for (int64_t k = 0; k < K; ++k) total += std::exp((logits[k] - m) / temperature);
  const float target = u * total;
  float running = 0;
  for (int64_t k = 0; k < K; ++k) {
    running += std::exp((logits[k] - m) / temperature);
    if (running > target) return k;
  }
  return K - 1;
}

}  // namespace

double mdn_nll_cpu(const float* head, const float* target, int64_t N, int64_t K, int64_t D,
                   const MdnLimits& limits, float scale, float* dhead) {
  const int64_t W = mdn_head_width(K, D);
  std::vector<double> rows(size_t(N), 0.0);
  parallel_for(N, [&](int64_t n) {
    rows[size_t(n)] =
        nll_row(head + n * W, target + n * D, K, D, limits, scale, dhead ? dhead + n * W : nullptr);
  });
  double sum = 0;  // in row order, whatever the thread count
  for (double r : rows) sum += r;
  return N > 0 ? sum / double(N) : 0.0;
}

void mdn_sample_cpu(const float* head, const float* keys, int64_t B, int64_t K, int64_t D,
                    const MdnLimits& limits, uint32_t frame, float temperature, float* out) {
  const int64_t W = mdn_head_width(K, D);
  for (int64_t b = 0; b < B; ++b) {
    const float* h = head + b * W;
    const PhiloxKeyRow row = philox_key_row(keys, b);
    const int64_t k =
        temperature == 0.0f
            ? std::max_element(h, h + K) - h
            : draw_component(
                  h, K, temperature,
                  philox_uniform(philox_draw(row, frame, 0, RngPurpose::mdn_component)[0]));
    for (int64_t d0 = 0; d0 < D; d0 += 4) {
      const std::array<float, 4> eps =
          temperature == 0.0f
              ? std::array<float, 4>{}
              : philox_normals(philox_draw(row, frame, uint32_t(d0 / 4), RngPurpose::mdn_normal));
      for (int64_t i = 0; i < 4 && d0 + i < D; ++i) {
        const int64_t d = d0 + i;
        const float mu = h[K + k * D + d];
        const float sigma = std::exp(clamp_log_sigma(h[K + K * D + k * D + d], limits));
        out[b * D + d] = temperature == 0.0f ? mu : mu + temperature * sigma * eps[i];
      }
    }
  }
}

void mdn_nll(Context& ctx, const Tensor& head, const Tensor& target, int64_t K,
             const MdnLimits& limits, float weight, Tensor& loss, Tensor* dhead) {
  check_head("mdn_nll", head, target, K);
  check_limits("mdn_nll", limits);
  expect_shape("mdn_nll", "loss", loss, {1});
  if (dhead) expect_shape("mdn_nll", "dhead", *dhead, head.shape());
  const int64_t N = target.dim(0), D = target.dim(1);
  if (N == 0) return;
  const float scale = weight / float(N);
  if (ctx.is_cpu()) {
    const double mean = mdn_nll_cpu(head.data(), target.data(), N, K, D, limits, scale,
                                    dhead ? dhead->data() : nullptr);
    loss.data()[0] += float(weight * mean);
    return;
  }
  const MdnNllPush p{uint32_t(N),          uint32_t(K),          uint32_t(D),
                     limits.log_sigma_min, limits.log_sigma_max, scale};
  // log π_k + log N(x | k) per (row, component), then each row's −log p, summed by reduce_sum
  // in a fixed order.
  Tensor density = ctx.empty({N, K}), rows = ctx.empty({N});
  auto& seq = ctx.sequence();
  auto& device = ctx.device();
  const uint32_t sg = device.subgroup_lanes();  // one subgroup per (row, component) pair
  const double nk = double(N) * double(K);
  seq.dispatch(device.kernel("mdn_nll", {sg}),
               {vk::in(head.buffer()), vk::in(target.buffer()), vk::out(density.buffer())}, p,
               groups_of(N * K),
               {nk * (3.0 * double(D) + 2.0 * K), 4.0 * (double(head.numel()) + nk)});
  seq.dispatch(device.kernel("mdn_nll_rows", {sg}),
               {vk::in(density.buffer()), vk::out(rows.buffer())}, p, groups_of((N + sg - 1) / sg),
               {3.0 * nk, 4.0 * (nk + double(N))});
  reduce_sum(ctx, rows, loss, 0, scale, false, true);
  if (!dhead) return;
  seq.dispatch(device.kernel("mdn_nll_grad", {sg}),
               {vk::in(head.buffer()), vk::in(target.buffer()), vk::in(density.buffer()),
                vk::in(rows.buffer()), vk::inout(dhead->buffer())},
               p, groups_of(N * K),
               {8.0 * double(head.numel()), 4.0 * (3.0 * double(head.numel()) + nk)});
}

void mdn_sample(Context& ctx, const Tensor& head, const Tensor& keys, int64_t K,
                const MdnLimits& limits, uint32_t frame, float temperature, Tensor& out) {
  check_head("mdn_sample", head, out, K);
  check_limits("mdn_sample", limits);
  check(temperature >= 0.0f && std::isfinite(temperature),
        [&] { return "mdn_sample: temperature " + std::to_string(temperature) + " is not >= 0"; });
  const int64_t B = out.dim(0), D = out.dim(1);
  expect_shape("mdn_sample", "keys", keys, {B, kPhiloxKeyWords});
  if (ctx.is_cpu())
    return mdn_sample_cpu(head.data(), keys.data(), B, K, D, limits, frame, temperature,
                          out.data());
  // One lane per item and block of 4 dims: each lane chooses its item's component itself (K
  // logits), so no lane waits for another.
  const int64_t blocks = B * ((D + 3) / 4);
  if (blocks == 0) return;
  const MdnSamplePush p{uint32_t(B),
                        uint32_t(K),
                        uint32_t(D),
                        frame,
                        limits.log_sigma_min,
                        limits.log_sigma_max,
                        temperature,
                        static_cast<uint32_t>(RngPurpose::mdn_component),
                        static_cast<uint32_t>(RngPurpose::mdn_normal)};
  ctx.sequence().dispatch(
      ctx.device().kernel("mdn_sample"),
      {vk::in(head.buffer()), vk::in(keys.buffer()), vk::out(out.buffer())}, p,
      groups_of((blocks + 63) / 64),
      {double(blocks) * (4.0 * K + 250.0), 4.0 * (double(blocks) * (K + 8.0) + 4.0 * B)});
}

}  // namespace casg
