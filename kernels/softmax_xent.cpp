#include "kernels/softmax_xent.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "kernels/parallel.hpp"
#include "kernels/reduce.hpp"
#include "runtime/kernel.hpp"

namespace casg {
namespace {

struct SoftmaxXentPush {
  uint32_t N, C;
  float scale;
};

void check_args(const Tensor& logits, const Tensor& targets, const Tensor& loss, int64_t loss_index,
                const Tensor* dlogits) {
  check(logits.rank() == 2,
        [&] { return "softmax_xent: logits " + shape_str(logits.shape()) + " are not [N, C]"; });
  const int64_t N = logits.dim(0), C = logits.dim(1);
  check(C >= 1, "softmax_xent: logits have no classes");
  expect_shape("softmax_xent", "targets", targets, {N});
  check(loss.rank() == 1 && loss_index >= 0 && loss_index < loss.numel(), [&] {
    return "softmax_xent: loss_index " + std::to_string(loss_index) + " is outside loss " +
           shape_str(loss.shape());
  });
  if (dlogits) expect_shape("softmax_xent", "dlogits", *dlogits, logits.shape());
  check(logits.numel() <= INT32_MAX, "softmax_xent: tensor too large");
}

// Row n's class, refused unless an integer in [0, C).
int64_t target_class(const float* targets, int64_t n, int64_t C) {
  const float t = targets[n];
  check(t >= 0.0f && t < float(C) && t == std::floor(t), [&] {
    return "softmax_xent: target " + std::to_string(t) + " of row " + std::to_string(n) +
           " is not a class in [0, " + std::to_string(C) + ")";
  });
  return int64_t(t);
}

// Row's −log softmax[t], and with dl its gradient times scale added to dl.
double xent_row(const float* l, int64_t C, int64_t t, float scale, float* dl) {
  const double m = *std::max_element(l, l + C);
  double s = 0;
  for (int64_t c = 0; c < C; ++c) s += std::exp(l[c] - m);
  if (dl)
    for (int64_t c = 0; c < C; ++c)
      dl[c] += float(scale * (std::exp(l[c] - m) / s - (c == t ? 1.0 : 0.0)));
  return (m - l[t]) + std::log(s);
}

}  // namespace

double softmax_xent_cpu(const float* logits, const float* targets, int64_t N, int64_t C,
                        float scale, float* dlogits) {
  std::vector<int64_t> classes(static_cast<size_t>(N));
  for (int64_t n = 0; n < N; ++n) classes[size_t(n)] = target_class(targets, n, C);
  std::vector<double> rows(size_t(N), 0.0);
  parallel_for(N, [&](int64_t n) {
    rows[size_t(n)] =
        xent_row(logits + n * C, C, classes[size_t(n)], scale, dlogits ? dlogits + n * C : nullptr);
  });
  double sum = 0;  // in row order, whatever the thread count
  for (double r : rows) sum += r;
  return N > 0 ? sum / double(N) : 0.0;
}

void softmax_xent(Context& ctx, const Tensor& logits, const Tensor& targets, float weight,
                  Tensor& loss, int64_t loss_index, Tensor* dlogits) {
  check_args(logits, targets, loss, loss_index, dlogits);
  const int64_t N = logits.dim(0), C = logits.dim(1);
  if (N == 0) return;
  const float scale = weight / float(N);
  if (ctx.is_cpu()) {
    const double mean = softmax_xent_cpu(logits.data(), targets.data(), N, C, scale,
                                         dlogits ? dlogits->data() : nullptr);
    loss.data()[loss_index] += float(weight * mean);
    return;
  }
  const SoftmaxXentPush p{uint32_t(N), uint32_t(C), scale};
  // One subgroup per row computes its −log softmax[t] (and, in the _grad variant, adds its
  // gradient); reduce_sum adds the rows in a fixed order.
  Tensor rows = ctx.empty({N});
  auto& device = ctx.device();
  const uint32_t sg = device.subgroup_lanes();
  // A lane's three passes over the classes stay within lavapipe's 65535 loop trips
  // (docs/RUNTIME.md).
  check(3 * ((C + sg - 1) / sg) < 65535,
        [&] { return "softmax_xent: C = " + std::to_string(C) + " classes: too many for a row"; });
  const uint32_t gx = static_cast<uint32_t>(std::min<int64_t>(N, 65535));
  const vk::Groups groups{gx, static_cast<uint32_t>((N + gx - 1) / gx), 1};
  const double nc = double(N) * double(C);
  if (dlogits)
    ctx.sequence().dispatch(device.kernel("softmax_xent_grad", {sg}),
                            {vk::in(logits.buffer()), vk::in(targets.buffer()),
                             vk::out(rows.buffer()), vk::inout(dlogits->buffer())},
                            p, groups, {6.0 * nc, 4.0 * (3.0 * nc + 2.0 * N)});
  else
    ctx.sequence().dispatch(
        device.kernel("softmax_xent", {sg}),
        {vk::in(logits.buffer()), vk::in(targets.buffer()), vk::out(rows.buffer())}, p, groups,
        {3.0 * nc, 4.0 * (nc + 2.0 * N)});
  reduce_sum(ctx, rows, loss, loss_index, scale, false, true);
}

}  // namespace casg
