#include "kernels/concat.hpp"

#include <algorithm>

#include "core/error.hpp"
#include "runtime/kernel.hpp"

namespace casg {
namespace {

struct CopyPush {
  uint32_t n, chunk, src_stride, dst_stride, src_off, dst_off, accumulate;
};

int normalize_dim(const char* op, const Tensor& t, int dim) {
  const int r = t.rank();
  check(dim >= -r && dim < r, std::string(op) + ": dim " + std::to_string(dim) +
                                  " out of range for " + shape_str(t.shape()));
  return dim < 0 ? dim + r : dim;
}

// The tensor as [outer, dim, inner].
int64_t outer_of(const Shape& s, int d) {
  int64_t n = 1;
  for (int i = 0; i < d; ++i) n *= s[i];
  return n;
}
int64_t inner_of(const Shape& s, int d) {
  int64_t n = 1;
  for (size_t i = d + 1; i < s.size(); ++i) n *= s[i];
  return n;
}

// Copies a [outer, len, inner] block: src's rows start at src_at (in dim units) of a dim of size
// src_dim, dst's at dst_at of dst_dim.
void copy_block(Context& ctx, const Tensor& src, Tensor& dst, int64_t outer, int64_t inner,
                int64_t len, int64_t src_dim, int64_t src_at, int64_t dst_dim, int64_t dst_at,
                bool accumulate) {
  const int64_t chunk = len * inner, n = outer * chunk;
  if (n == 0) return;
  if (ctx.is_cpu()) {
    detail::strided_copy_cpu(src.data() + src_at * inner, dst.data() + dst_at * inner, outer, chunk,
                             src_dim * inner, dst_dim * inner, accumulate);
    return;
  }
  check(src.numel() <= INT32_MAX && dst.numel() <= INT32_MAX, "concat/slice: tensor too large");
  CopyPush p{static_cast<uint32_t>(n),
             static_cast<uint32_t>(chunk),
             static_cast<uint32_t>(src_dim * inner),
             static_cast<uint32_t>(dst_dim * inner),
             static_cast<uint32_t>(src_at * inner),
             static_cast<uint32_t>(dst_at * inner),
             accumulate ? 1u : 0u};
  const uint32_t groups = static_cast<uint32_t>((n + 255) / 256);
  const uint32_t gx = std::min<uint32_t>(groups, 65535), gy = (groups + gx - 1) / gx;
  ctx.sequence().dispatch(
      ctx.device().kernel("strided_copy"),
      {vk::in(src.buffer()), accumulate ? vk::inout(dst.buffer()) : vk::out(dst.buffer())}, p,
      {gx, gy, 1}, {accumulate ? double(n) : 0.0, 4.0 * n * (accumulate ? 3 : 2)});
}

// Shapes equal except along d.
void expect_same_but(const char* op, const Tensor& a, const Tensor& b, int d) {
  bool ok = a.rank() == b.rank();
  for (int i = 0; ok && i < a.rank(); ++i) ok = i == d || a.dim(i) == b.dim(i);
  check(ok, std::string(op) + ": shapes " + shape_str(a.shape()) + " and " + shape_str(b.shape()) +
                " differ outside dim " + std::to_string(d));
}

}  // namespace

namespace detail {
void strided_copy_cpu(const float* src, float* dst, int64_t outer, int64_t chunk,
                      int64_t src_stride, int64_t dst_stride, bool accumulate) {
  for (int64_t o = 0; o < outer; ++o) {
    const float* s = src + o * src_stride;
    float* d = dst + o * dst_stride;
    if (accumulate)
      for (int64_t e = 0; e < chunk; ++e) d[e] += s[e];
    else
      std::copy(s, s + chunk, d);
  }
}
}  // namespace detail

void concat(Context& ctx, const std::vector<Tensor>& inputs, int dim, Tensor& out) {
  check(!inputs.empty(), "concat: no inputs");
  const int d = normalize_dim("concat", out, dim);
  int64_t total = 0;
  for (const Tensor& t : inputs) {
    expect_same_but("concat", t, out, d);
    total += t.dim(d);
  }
  check(total == out.dim(d), "concat: inputs sum to " + std::to_string(total) + " along dim " +
                                 std::to_string(d) + ", output " + shape_str(out.shape()) +
                                 " has " + std::to_string(out.dim(d)));
  const int64_t outer = outer_of(out.shape(), d), inner = inner_of(out.shape(), d);
  int64_t at = 0;
  for (const Tensor& t : inputs) {
    copy_block(ctx, t, out, outer, inner, t.dim(d), t.dim(d), 0, out.dim(d), at, false);
    at += t.dim(d);
  }
}

void slice(Context& ctx, const Tensor& x, int dim, int64_t start, int64_t length, Tensor& out) {
  const int d = normalize_dim("slice", x, dim);
  check(start >= 0 && length >= 0 && start + length <= x.dim(d),
        "slice: range [" + std::to_string(start) + ", " + std::to_string(start + length) +
            ") outside dim " + std::to_string(d) + " of " + shape_str(x.shape()));
  Shape want = x.shape();
  want[d] = length;
  expect_shape("slice", "output", out, want);
  copy_block(ctx, x, out, outer_of(want, d), inner_of(want, d), length, x.dim(d), start, length, 0,
             false);
}

void concat_backward(Context& ctx, const Tensor& dy, int dim, const std::vector<Tensor*>& dxs) {
  const int d = normalize_dim("concat_backward", dy, dim);
  int64_t total = 0;
  for (Tensor* t : dxs) {
    check(t != nullptr, "concat_backward: null gradient (pass every input's, sizes are needed)");
    expect_same_but("concat_backward", *t, dy, d);
    total += t->dim(d);
  }
  check(total == dy.dim(d), "concat_backward: gradients sum to " + std::to_string(total) +
                                " along dim " + std::to_string(d) + ", dy " +
                                shape_str(dy.shape()) + " has " + std::to_string(dy.dim(d)));
  int64_t at = 0;
  for (Tensor* t : dxs) {
    slice(ctx, dy, d, at, t->dim(d), *t);
    at += t->dim(d);
  }
}

void slice_backward(Context& ctx, const Tensor& dy, int dim, int64_t start, Tensor& dx) {
  const int d = normalize_dim("slice_backward", dx, dim);
  expect_same_but("slice_backward", dy, dx, d);
  const int64_t length = dy.dim(d);
  check(start >= 0 && start + length <= dx.dim(d),
        "slice_backward: range [" + std::to_string(start) + ", " + std::to_string(start + length) +
            ") outside dim " + std::to_string(d) + " of " + shape_str(dx.shape()));
  copy_block(ctx, dy, dx, outer_of(dy.shape(), d), inner_of(dy.shape(), d), length, length, 0,
             dx.dim(d), start, true);
}

}  // namespace casg
