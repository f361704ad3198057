#include "kernels/concat.hpp"

#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

using test::Guarded;

// Element index of multi-index idx in shape s.
int64_t flat(const Shape& s, const std::vector<int64_t>& idx) {
  int64_t f = 0;
  for (size_t i = 0; i < s.size(); ++i) f = f * s[i] + idx[i];
  return f;
}

// Naive concat: walk every output element's multi-index.
std::vector<float> naive_concat(const std::vector<std::vector<float>>& in,
                                const std::vector<Shape>& shapes, int d, const Shape& out) {
  std::vector<float> y(static_cast<size_t>(shape_numel(out)));
  std::vector<int64_t> idx(out.size(), 0);
  for (int64_t f = 0; f < shape_numel(out); ++f) {
    int64_t rem = f;
    for (int i = int(out.size()) - 1; i >= 0; --i) {
      idx[i] = rem % out[i];
      rem /= out[i];
    }
    int64_t at = idx[d];
    size_t k = 0;
    while (at >= shapes[k][d]) at -= shapes[k++][d];
    auto src = idx;
    src[d] = at;
    y[f] = in[k][flat(shapes[k], src)];
  }
  return y;
}

struct Case {
  Shape out;
  int dim;
  std::vector<int64_t> sizes;  // along dim
};
const Case kCases[] = {
    {{1}, 0, {1}},
    {{7}, 0, {3, 4}},
    {{2, 5}, 1, {1, 3, 1}},
    {{3, 13, 7}, 1, {5, 8}},
    {{3, 13, 7}, -1, {2, 5}},
    {{6, 5, 11}, 0, {1, 2, 3}},
    {{2, 3, 4, 5}, 2, {1, 3}},
    {{4, 700, 97}, 2, {64, 33}},
};

TEST(Concat, MatchesNaiveOnBothBackends) {
  uint32_t seed = 1;
  for (const Case& c : kCases) {
    const int d = c.dim < 0 ? c.dim + int(c.out.size()) : c.dim;
    std::vector<Shape> shapes;
    std::vector<std::vector<float>> values;
    for (int64_t s : c.sizes) {
      Shape sh = c.out;
      sh[d] = s;
      shapes.push_back(sh);
      values.push_back(test::random_vector(shape_numel(sh), seed++));
    }
    const auto want = naive_concat(values, shapes, d, c.out);
    for (int backend = 0; backend < 2; ++backend) {
      Context ctx = backend ? Context::vulkan() : Context::cpu();
      std::vector<Tensor> ins;
      for (size_t i = 0; i < shapes.size(); ++i) ins.push_back(ctx.from(shapes[i], values[i]));
      Guarded y(ctx, c.out);
      concat(ctx, ins, c.dim, y.tensor());
      test::expect_close(y.read(), want, 0.0,
                         "concat " + shape_str(c.out) + (backend ? " vulkan" : " cpu"));
    }
  }
}

TEST(Concat, SliceAndBackwardsInvertConcat) {
  uint32_t seed = 100;
  for (const Case& c : kCases) {
    const int d = c.dim < 0 ? c.dim + int(c.out.size()) : c.dim;
    const auto full = test::random_vector(shape_numel(c.out), seed++);
    for (int backend = 0; backend < 2; ++backend) {
      Context ctx = backend ? Context::vulkan() : Context::cpu();
      Tensor x = ctx.from(c.out, full);
      // Slices, concatenated back, give x.
      std::vector<Tensor> parts;
      int64_t at = 0;
      for (int64_t s : c.sizes) {
        Shape sh = c.out;
        sh[d] = s;
        Guarded part(ctx, sh);
        slice(ctx, x, c.dim, at, s, part.tensor());
        const auto got = part.read();
        parts.push_back(ctx.from(sh, got));
        at += s;
      }
      Guarded back(ctx, c.out);
      concat(ctx, parts, c.dim, back.tensor());
      test::expect_close(back.read(), full, 0.0, "slice/concat " + shape_str(c.out));
      // concat_backward gives the same slices.
      std::vector<Guarded> grads;
      std::vector<Tensor*> ptrs;
      grads.reserve(parts.size());
      for (const Tensor& p : parts) grads.emplace_back(ctx, p.shape());
      for (auto& g : grads) ptrs.push_back(&g.tensor());
      concat_backward(ctx, x, c.dim, ptrs);
      for (size_t i = 0; i < parts.size(); ++i)
        test::expect_close(grads[i].read(), ctx.read(parts[i]), 0.0, "concat_backward");
      // slice_backward of each part into a base adds it in place: base + x.
      const auto base = test::random_vector(shape_numel(c.out), seed++);
      Guarded dx(ctx, c.out, base);
      at = 0;
      for (size_t i = 0; i < parts.size(); ++i) {
        slice_backward(ctx, parts[i], c.dim, at, dx.tensor());
        at += c.sizes[i];
      }
      std::vector<float> want(base.size());
      for (size_t i = 0; i < base.size(); ++i) want[i] = base[i] + full[i];
      test::expect_close(dx.read(), want, 1e-7, "slice_backward " + shape_str(c.out));
    }
  }
}

TEST(Concat, RejectsBadShapes) {
  Context gpu = Context::vulkan();
  Tensor a = gpu.zeros({2, 3}), b = gpu.zeros({2, 4}), c = gpu.zeros({3, 3});
  Tensor out = gpu.zeros({2, 7});
  EXPECT_NO_THROW(concat(gpu, {a, b}, 1, out));
  EXPECT_THROW(concat(gpu, {a, c}, 1, out), Error);  // differs outside dim
  EXPECT_THROW(concat(gpu, {a, a}, 1, out), Error);  // sizes sum to 6
  EXPECT_THROW(concat(gpu, {a, b}, 2, out), Error);  // dim out of range
  EXPECT_THROW(concat(gpu, {}, 0, out), Error);
  Tensor s = gpu.zeros({2, 3});
  EXPECT_THROW(slice(gpu, out, 1, 5, 3, s), Error);  // past the end
  EXPECT_THROW(slice(gpu, out, 1, 0, 2, s), Error);  // output shape
  EXPECT_THROW(slice_backward(gpu, b, 1, 4, out), Error);
}

}  // namespace
}  // namespace casg
