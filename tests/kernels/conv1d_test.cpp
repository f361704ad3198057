#include "kernels/conv1d.hpp"

#include <algorithm>

#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

using test::Guarded;

struct ConvCase {
  int64_t B, Cin, T, Cout, K;
  Conv1dArgs a;
  bool bias = true;
};

// The definition, six nested loops, in T (double for finite differences). No activation.
template <class T_>
std::vector<T_> naive_conv(const ConvCase& c, const std::vector<T_>& x, const std::vector<T_>& w,
                           const std::vector<T_>& b) {
  const int64_t Tout = conv1d_output_length(c.T, c.K, c.a);
  const int64_t cin_g = c.Cin / c.a.groups, cout_g = c.Cout / c.a.groups;
  std::vector<T_> y(static_cast<size_t>(c.B * c.Cout * Tout));
  for (int64_t n = 0; n < c.B; ++n)
    for (int64_t co = 0; co < c.Cout; ++co)
      for (int64_t t = 0; t < Tout; ++t) {
        T_ acc = c.bias ? b[co] : T_(0);
        const int64_t g = co / cout_g;
        for (int64_t ci = 0; ci < cin_g; ++ci)
          for (int64_t k = 0; k < c.K; ++k) {
            int64_t s = t * c.a.stride + k * c.a.dilation - c.a.pad_left;
            if (s < 0 || s >= c.T) {
              if (c.a.padding == Padding::zero) continue;
              s = std::clamp<int64_t>(s, 0, c.T - 1);
            }
            acc += w[(co * cin_g + ci) * c.K + k] * x[(n * c.Cin + g * cin_g + ci) * c.T + s];
          }
        y[(n * c.Cout + co) * Tout + t] = acc;
      }
  return y;
}

Conv1dDims dims(const ConvCase& c) { return {c.B, c.Cin, c.T, c.Cout, c.K}; }

Conv1dArgs args(int64_t stride, int64_t dil, int64_t groups, int64_t pl, int64_t pr, Padding pad,
                Activation act = Activation::none) {
  return {.stride = stride,
          .dilation = dil,
          .groups = groups,
          .pad_left = pl,
          .pad_right = pr,
          .padding = pad,
          .act = act};
}

const std::vector<ConvCase>& cases() {
  static const std::vector<ConvCase> all = {
      {1, 1, 1, 1, 1, args(1, 1, 1, 0, 0, Padding::zero)},
      {1, 1, 7, 1, 3, args(1, 1, 1, 1, 1, Padding::replicate)},
      {2, 3, 13, 5, 3, args(1, 1, 1, 1, 1, Padding::zero)},
      {2, 6, 29, 9, 5, args(2, 1, 3, 2, 2, Padding::replicate), false},
      {1, 4, 31, 4, 3, args(1, 3, 4, 3, 3, Padding::zero)},        // depthwise, dilated
      {3, 7, 37, 11, 4, args(3, 2, 1, 4, 1, Padding::replicate)},  // even K, uneven pad
      {1, 5, 17, 13, 7, args(1, 1, 1, 6, 0, Padding::zero)},       // causal
      {2, 8, 5, 16, 9, args(1, 1, 2, 4, 4, Padding::replicate)},   // pad near T
      {1, 2, 2, 3, 1, args(1, 1, 1, 3, 2, Padding::replicate)},    // pad wider than T
      {2, 16, 100, 24, 31, args(1, 1, 1, 15, 15, Padding::replicate)},
  };
  return all;
}

TEST(Conv1d, CpuReferenceMatchesNaiveLoops) {
  uint32_t seed = 1;
  for (const auto& c : cases()) {
    const int64_t Tout = conv1d_output_length(c.T, c.K, c.a);
    auto x = test::random_vector(c.B * c.Cin * c.T, seed++);
    auto w = test::random_vector(c.Cout * (c.Cin / c.a.groups) * c.K, seed++);
    auto b = test::random_vector(c.Cout, seed++);
    std::vector<float> y(static_cast<size_t>(c.B * c.Cout * Tout));
    conv1d_forward_cpu(dims(c), c.a, x.data(), w.data(), c.bias ? b.data() : nullptr, y.data());
    test::expect_close(y, naive_conv<float>(c, x, w, b), 1e-5, "conv1d cpu vs naive");
  }
}

// Every shape on every tile the tuner may choose (kernels/variants.hpp), and on 1 x 1.
TEST(Conv1d, ForwardMatchesReference) {
  Context gpu = Context::vulkan();
  std::vector<TileVariant> tiles = conv1d_candidates();
  tiles.push_back({1, 1});
  const Activation acts[] = {Activation::none, Activation::relu, Activation::gelu,
                             Activation::tanh};
  for (const TileVariant& tile : tiles) {
    uint32_t seed = 100;
    int i = 0;
    for (auto c : cases()) {
      c.a.act = acts[i++ % 4];
      const int64_t Tout = conv1d_output_length(c.T, c.K, c.a);
      const int64_t wn = c.Cout * (c.Cin / c.a.groups) * c.K;
      auto x = test::random_vector(c.B * c.Cin * c.T, seed++);
      auto w = test::random_vector(wn, seed++);
      auto b = test::random_vector(c.Cout, seed++);
      std::vector<float> want(static_cast<size_t>(c.B * c.Cout * Tout));
      conv1d_forward_cpu(dims(c), c.a, x.data(), w.data(), c.bias ? b.data() : nullptr,
                         want.data());
      Tensor tx = gpu.from({c.B, c.Cin, c.T}, x),
             tw = gpu.from({c.Cout, c.Cin / c.a.groups, c.K}, w);
      Tensor tb = c.bias ? gpu.from({c.Cout}, b) : Tensor();
      Guarded y(gpu, {c.B, c.Cout, Tout});
      conv1d_forward(gpu, tx, tw, tb, y.tensor(), c.a, tile);
      test::expect_close(y.read(), want, 1e-4,
                         "conv1d " + std::to_string(c.Cin) + "->" + std::to_string(c.Cout) + " k" +
                             std::to_string(c.K) + " T" + std::to_string(c.T) + " tile " +
                             tile.name());
    }
  }
}

TEST(Conv1d, LargeCase) {  // the ZeroEGGS speech encoder layer: 64 -> 64, k31, replicate
  Context gpu = Context::vulkan();
  ConvCase c{1, 64, 512, 64, 31, args(1, 1, 1, 15, 15, Padding::replicate)};
  auto x = test::random_vector(c.Cin * c.T, 5), w = test::random_vector(c.Cout * c.Cin * c.K, 6);
  auto b = test::random_vector(c.Cout, 7);
  std::vector<float> want(static_cast<size_t>(c.Cout * c.T));
  conv1d_forward_cpu(dims(c), c.a, x.data(), w.data(), b.data(), want.data());
  Tensor tx = gpu.from({1, c.Cin, c.T}, x), tw = gpu.from({c.Cout, c.Cin, c.K}, w);
  Tensor tb = gpu.from({c.Cout}, b);
  Guarded y(gpu, {1, c.Cout, c.T});
  conv1d_forward(gpu, tx, tw, tb, y.tensor(), c.a);
  test::expect_close(y.read(), want, 1e-4, "conv1d 64ch k31 T512");

  auto dy = test::random_vector(c.Cout * c.T, 8), dw0 = test::random_vector(w.size(), 9);
  std::vector<float> dx(x.size()), dw = dw0, db(c.Cout, 0.0f);
  conv1d_backward_cpu(dims(c), c.a, dy.data(), x.data(), w.data(), dx.data(), dw.data(), db.data());
  Tensor tdy = gpu.from({1, c.Cout, c.T}, dy);
  Guarded gdx(gpu, {1, c.Cin, c.T}), gdw(gpu, {c.Cout, c.Cin, c.K}, dw0),
      gdb(gpu, {c.Cout}, std::vector<float>(c.Cout, 0.0f));
  conv1d_backward(gpu, tdy, tx, tw, &gdx.tensor(), &gdw.tensor(), &gdb.tensor(), c.a);
  test::expect_close(gdx.read(), dx, 1e-4, "conv1d 64ch k31 T512 dx");
  test::expect_close(gdw.read(), dw, 1e-4, "conv1d 64ch k31 T512 dw");
  test::expect_close(gdb.read(), db, 1e-4, "conv1d 64ch k31 T512 db");
}

TEST(Conv1d, BackwardCpuMatchesFiniteDifferences) {
  // L = sum(y * r); dL/dx, dL/dw, dL/db by central differences of the double naive conv.
  const ConvCase small[] = {
      {2, 4, 9, 6, 3, args(2, 1, 2, 2, 1, Padding::replicate)},
      {1, 3, 6, 2, 4, args(1, 2, 1, 3, 2, Padding::zero)},
      {1, 2, 3, 2, 5, args(1, 1, 1, 4, 4, Padding::replicate)},
  };
  uint32_t seed = 300;
  for (const auto& c : small) {
    const int64_t Tout = conv1d_output_length(c.T, c.K, c.a);
    auto x = test::random_vector(c.B * c.Cin * c.T, seed++);
    auto w = test::random_vector(c.Cout * (c.Cin / c.a.groups) * c.K, seed++);
    auto b = test::random_vector(c.Cout, seed++);
    auto r = test::random_vector(c.B * c.Cout * Tout, seed++);
    std::vector<float> dx(x.size()), dw(w.size(), 0.0f), db(b.size(), 0.0f);
    conv1d_backward_cpu(dims(c), c.a, r.data(), x.data(), w.data(), dx.data(), dw.data(),
                        db.data());
    std::vector<double> xd(x.begin(), x.end()), wd(w.begin(), w.end()), bd(b.begin(), b.end());
    auto loss = [&] {
      auto y = naive_conv<double>(c, xd, wd, bd);
      double l = 0;
      for (size_t i = 0; i < y.size(); ++i) l += y[i] * r[i];
      return l;
    };
    auto fd = [&](std::vector<double>& v) { return test::central_differences(v, loss, 1e-4); };
    test::expect_close(dx, fd(xd), 1e-4, "conv1d dx vs finite differences");
    test::expect_close(dw, fd(wd), 1e-4, "conv1d dw vs finite differences");
    test::expect_close(db, fd(bd), 1e-4, "conv1d db vs finite differences");
  }
}

TEST(Conv1d, BackwardMatchesReference) {
  Context gpu = Context::vulkan();
  uint32_t seed = 500;
  for (const auto& c : cases()) {
    const int64_t Tout = conv1d_output_length(c.T, c.K, c.a);
    const Shape ws{c.Cout, c.Cin / c.a.groups, c.K};
    auto x = test::random_vector(c.B * c.Cin * c.T, seed++);
    auto w = test::random_vector(shape_numel(ws), seed++);
    auto dy = test::random_vector(c.B * c.Cout * Tout, seed++);
    auto dw0 = test::random_vector(shape_numel(ws), seed++);  // accumulated into
    auto db0 = test::random_vector(c.Cout, seed++);
    std::vector<float> dx(x.size()), dw = dw0, db = db0;
    conv1d_backward_cpu(dims(c), c.a, dy.data(), x.data(), w.data(), dx.data(), dw.data(),
                        db.data());
    Tensor tx = gpu.from({c.B, c.Cin, c.T}, x), tw = gpu.from(ws, w);
    Tensor tdy = gpu.from({c.B, c.Cout, Tout}, dy);
    Guarded gdx(gpu, {c.B, c.Cin, c.T}), gdw(gpu, ws, dw0), gdb(gpu, {c.Cout}, db0);
    conv1d_backward(gpu, tdy, tx, tw, &gdx.tensor(), &gdw.tensor(), &gdb.tensor(), c.a);
    const std::string what = "conv1d backward k" + std::to_string(c.K) + " T" + std::to_string(c.T);
    test::expect_close(gdx.read(), dx, 1e-4, what + " dx");
    test::expect_close(gdw.read(), dw, 1e-4, what + " dw");
    test::expect_close(gdb.read(), db, 1e-4, what + " db");
  }
}

TEST(Conv1d, RejectsBadShapes) {
  Context gpu = Context::vulkan();
  Tensor x = gpu.zeros({1, 4, 10}), w = gpu.zeros({6, 4, 3}), y = gpu.zeros({1, 6, 8});
  Conv1dArgs a;
  EXPECT_NO_THROW(conv1d_forward(gpu, x, w, Tensor(), y, a));
  Tensor wrong_w = gpu.zeros({6, 3, 3}), wrong_y = gpu.zeros({1, 6, 10});
  EXPECT_THROW(conv1d_forward(gpu, x, wrong_w, Tensor(), y, a), Error);
  EXPECT_THROW(conv1d_forward(gpu, x, w, Tensor(), wrong_y, a), Error);
  EXPECT_THROW(conv1d_forward(gpu, x, w, gpu.zeros({5}), y, a), Error);
  const Conv1dArgs g3{.groups = 3};  // does not divide 4
  EXPECT_THROW(conv1d_forward(gpu, x, w, Tensor(), y, g3), Error);
  Tensor tiny = gpu.zeros({1, 4, 2});  // shorter than the kernel, no padding
  EXPECT_THROW(conv1d_forward(gpu, tiny, w, Tensor(), y, a), Error);
  Tensor dx = gpu.zeros({1, 4, 9});
  EXPECT_THROW(conv1d_backward(gpu, y, x, w, &dx, nullptr, nullptr, a), Error);
}

}  // namespace
}  // namespace casg
