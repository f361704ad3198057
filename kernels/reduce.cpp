#include "kernels/reduce.hpp"

#include <algorithm>
#include <vector>

#include "core/error.hpp"
#include "core/narrow.hpp"
#include "kernels/parallel.hpp"
#include "runtime/kernel.hpp"

namespace casg {
namespace {

struct ReducePush {
  uint32_t n, x_off, y_off, per_group, mode, accumulate;
  float scale;
};

constexpr int64_t kLanes = 256, kMaxGroups = 1024;

// Elements per workgroup so that at most kMaxGroups groups cover n.
int64_t per_group(int64_t n) {
  const int64_t iters = std::max<int64_t>(1, (n + kLanes * kMaxGroups - 1) / (kLanes * kMaxGroups));
  return iters * kLanes;
}

void dispatch(Context& ctx, const Tensor& x, int64_t n, Tensor& y, int64_t y_off, int64_t per,
              int64_t groups, bool squares, bool accumulate, float scale) {
  ReducePush push{to_u32(n, "reduce: n"),
                  0,
                  to_u32(y_off, "reduce: y_off"),
                  to_u32(per, "reduce: per"),
                  squares ? 1u : 0u,
                  accumulate ? 1u : 0u,
                  scale};
  ctx.sequence().dispatch(
      ctx.device().kernel("reduce"),
      {vk::in(x.buffer()), accumulate ? vk::inout(y.buffer()) : vk::out(y.buffer())}, push,
      {to_u32(groups, "reduce: groups"), 1, 1}, {double(n), 4.0 * n});
}

// Partial sums over fixed blocks, added in block order: deterministic whatever the threads.
double sum_cpu(const Tensor& x, bool squares) {
  const float* d = x.data();
  const int64_t n = x.numel();
  std::vector<double> partial(size_t((n + kParallelBlock - 1) / kParallelBlock), 0.0);
  parallel_blocks(n, [&](int64_t begin, int64_t end) {
    double s = 0;
    for (int64_t i = begin; i < end; ++i) s += squares ? double(d[i]) * d[i] : double(d[i]);
    partial[size_t(begin / kParallelBlock)] = s;
  });
  double s = 0;
  for (double p : partial) s += p;
  return s;
}

}  // namespace

void sum_of_squares(Context& ctx, const std::vector<const Tensor*>& xs, Tensor& out,
                    int64_t out_index, float scale, bool accumulate) {
  check(out_index >= 0 && out_index < out.numel(), "reduce: out_index outside the output");
  if (ctx.is_cpu()) {
    double s = 0;
    for (const Tensor* x : xs) s += sum_cpu(*x, true);
    float& o = out.data()[out_index];
    o = (accumulate ? o : 0.0f) + static_cast<float>(scale * s);
    return;
  }
  int64_t total = 0;
  for (const Tensor* x : xs)
    total += x->numel() ? (x->numel() + per_group(x->numel()) - 1) / per_group(x->numel()) : 0;
  Tensor partials = ctx.zeros({std::max<int64_t>(total, 1)});
  int64_t at = 0;
  for (const Tensor* x : xs) {
    const int64_t n = x->numel();
    if (n == 0) continue;
    const int64_t per = per_group(n), groups = (n + per - 1) / per;
    dispatch(ctx, *x, n, partials, at, per, groups, true, false, 1.0f);
    at += groups;
  }
  dispatch(ctx, partials, std::max<int64_t>(total, 1), out, out_index, std::max<int64_t>(total, 1),
           1, false, accumulate, scale);
}

void reduce_sum(Context& ctx, const Tensor& x, Tensor& out, int64_t out_index, float scale,
                bool squares, bool accumulate) {
  check(out_index >= 0 && out_index < out.numel(), "reduce: out_index outside the output");
  if (ctx.is_cpu()) {
    float& o = out.data()[out_index];
    o = (accumulate ? o : 0.0f) + static_cast<float>(scale * sum_cpu(x, squares));
    return;
  }
  const int64_t n = x.numel();
  if (n == 0) {
    Tensor zero = ctx.zeros({1});
    dispatch(ctx, zero, 1, out, out_index, 1, 1, false, accumulate, 0.0f);
    return;
  }
  const int64_t per = per_group(n), groups = (n + per - 1) / per;
  if (groups == 1) {
    dispatch(ctx, x, n, out, out_index, per, 1, squares, accumulate, scale);
    return;
  }
  Tensor partials = ctx.zeros({groups});
  dispatch(ctx, x, n, partials, 0, per, groups, squares, false, 1.0f);
  dispatch(ctx, partials, groups, out, out_index, groups, 1, false, accumulate, scale);
}

}  // namespace casg
