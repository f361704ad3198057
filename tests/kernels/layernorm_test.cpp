#include "kernels/layernorm.hpp"

#include <cmath>

#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

using test::Guarded;

// The definition with E[x^2] - E[x]^2, in double.
std::vector<double> naive_layernorm(const std::vector<double>& x, const std::vector<double>& g,
                                    const std::vector<double>& b, int64_t rows, int64_t D,
                                    double eps) {
  std::vector<double> y(x.size());
  for (int64_t r = 0; r < rows; ++r) {
    double s = 0, s2 = 0;
    for (int64_t i = 0; i < D; ++i) {
      s += x[r * D + i];
      s2 += x[r * D + i] * x[r * D + i];
    }
    const double mu = s / D, var = s2 / D - mu * mu;
    for (int64_t i = 0; i < D; ++i)
      y[r * D + i] = (x[r * D + i] - mu) / std::sqrt(var + eps) * (g.empty() ? 1 : g[i]) +
                     (b.empty() ? 0 : b[i]);
  }
  return y;
}

std::vector<double> to_double(const std::vector<float>& v) { return {v.begin(), v.end()}; }
std::vector<float> to_float(const std::vector<double>& v) { return {v.begin(), v.end()}; }

const std::pair<int64_t, int64_t> kShapes[] = {{1, 1},  {1, 7},    {3, 13},   {17, 64},
                                               {5, 97}, {31, 130}, {2, 1031}, {128, 768}};

TEST(LayerNorm, CpuReferenceMatchesNaive) {
  uint32_t seed = 1;
  for (auto [rows, D] : kShapes) {
    auto x = test::random_vector(rows * D, seed++, -2, 3);
    auto g = test::random_vector(D, seed++), b = test::random_vector(D, seed++);
    std::vector<float> y(x.size());
    layernorm_forward_cpu(x.data(), g.data(), b.data(), 1e-5f, rows, D, y.data(), nullptr, nullptr);
    test::expect_close(
        y, to_float(naive_layernorm(to_double(x), to_double(g), to_double(b), rows, D, 1e-5)), 1e-5,
        "layernorm cpu vs naive");
  }
}

TEST(LayerNorm, ForwardMatchesReference) {
  Context gpu = Context::vulkan();
  uint32_t seed = 50;
  for (bool affine : {true, false})
    for (auto [rows, D] : kShapes) {
      auto x = test::random_vector(rows * D, seed++, -2, 3);
      auto g = test::random_vector(D, seed++), b = test::random_vector(D, seed++);
      std::vector<float> y(x.size()), mean(rows), rstd(rows);
      layernorm_forward_cpu(x.data(), affine ? g.data() : nullptr, affine ? b.data() : nullptr,
                            1e-5f, rows, D, y.data(), mean.data(), rstd.data());
      Tensor tx = gpu.from({rows, D}, x);
      Tensor tg = affine ? gpu.from({D}, g) : Tensor(), tb = affine ? gpu.from({D}, b) : Tensor();
      Guarded gy(gpu, {rows, D}), gm(gpu, {rows}), gr(gpu, {rows});
      layernorm_forward(gpu, tx, tg, tb, 1e-5f, gy.tensor(), &gm.tensor(), &gr.tensor());
      const std::string what = "layernorm " + std::to_string(rows) + "x" + std::to_string(D);
      test::expect_close(gy.read(), y, 1e-4, what);
      test::expect_close(gm.read(), mean, 1e-4, what + " mean");
      test::expect_close(gr.read(), rstd, 1e-4, what + " rstd");
    }
}

TEST(LayerNorm, BackwardCpuMatchesFiniteDifferences) {
  for (auto [rows, D] : {std::pair<int64_t, int64_t>{3, 5}, {2, 11}, {1, 1}}) {
    auto x = test::random_vector(rows * D, 7, -2, 2), g = test::random_vector(D, 8);
    auto b = test::random_vector(D, 9), r = test::random_vector(rows * D, 10);
    std::vector<float> y(x.size()), mean(rows), rstd(rows), dx(x.size()), dg(D, 0.0f), db(D, 0.0f);
    const float eps = 1e-3f;  // keeps D = 1 (zero variance) well conditioned
    layernorm_forward_cpu(x.data(), g.data(), b.data(), eps, rows, D, y.data(), mean.data(),
                          rstd.data());
    layernorm_backward_cpu(r.data(), x.data(), g.data(), mean.data(), rstd.data(), rows, D,
                           dx.data(), dg.data(), db.data());
    auto xd = to_double(x), gd = to_double(g), bd = to_double(b);
    auto loss = [&] {
      auto yy = naive_layernorm(xd, gd, bd, rows, D, eps);
      double l = 0;
      for (size_t i = 0; i < yy.size(); ++i) l += yy[i] * r[i];
      return l;
    };
    auto fd = [&](std::vector<double>& v) { return test::central_differences(v, loss, 1e-5); };
    const std::string what = "layernorm fd " + std::to_string(rows) + "x" + std::to_string(D);
    if (D > 1)
      test::expect_close(dx, fd(xd), 1e-4, what + " dx");
    else
      for (float v : dx) EXPECT_NEAR(v, 0.0f, 1e-6f) << what;  // y does not depend on x
    test::expect_close(dg, fd(gd), 1e-4, what + " dgamma");
    test::expect_close(db, fd(bd), 1e-4, what + " dbeta");
  }
}

TEST(LayerNorm, BackwardMatchesReference) {
  Context gpu = Context::vulkan();
  uint32_t seed = 200;
  for (bool affine : {true, false})
    for (auto [rows, D] : kShapes) {
      auto x = test::random_vector(rows * D, seed++, -2, 3),
           dy = test::random_vector(rows * D, seed++);
      auto g = test::random_vector(D, seed++), b = test::random_vector(D, seed++);
      auto dg0 = test::random_vector(D, seed++), db0 = test::random_vector(D, seed++);
      std::vector<float> y(x.size()), mean(rows), rstd(rows), dx(x.size()), dg = dg0, db = db0;
      const float* gp = affine ? g.data() : nullptr;
      layernorm_forward_cpu(x.data(), gp, affine ? b.data() : nullptr, 1e-5f, rows, D, y.data(),
                            mean.data(), rstd.data());
      layernorm_backward_cpu(dy.data(), x.data(), gp, mean.data(), rstd.data(), rows, D, dx.data(),
                             affine ? dg.data() : nullptr, affine ? db.data() : nullptr);
      Tensor tx = gpu.from({rows, D}, x), tdy = gpu.from({rows, D}, dy);
      Tensor tm = gpu.from({rows}, mean), tr = gpu.from({rows}, rstd);
      Tensor tg = affine ? gpu.from({D}, g) : Tensor();
      Guarded gdx(gpu, {rows, D}), gdg(gpu, {D}, dg0), gdb(gpu, {D}, db0);
      layernorm_backward(gpu, tdy, tx, tg, tm, tr, &gdx.tensor(), affine ? &gdg.tensor() : nullptr,
                         affine ? &gdb.tensor() : nullptr);
      const std::string what =
          "layernorm backward " + std::to_string(rows) + "x" + std::to_string(D);
      test::expect_close(gdx.read(), dx, 1e-4, what + " dx");
      if (affine) {
        test::expect_close(gdg.read(), dg, 1e-4, what + " dgamma");
        test::expect_close(gdb.read(), db, 1e-4, what + " dbeta");
      }
    }
}

TEST(LayerNorm, RejectsBadShapes) {
  Context gpu = Context::vulkan();
  Tensor x = gpu.zeros({4, 6}), y = gpu.zeros({4, 6}), g = gpu.zeros({6}), b = gpu.zeros({6});
  EXPECT_NO_THROW(layernorm_forward(gpu, x, g, b, 1e-5f, y));
  Tensor g5 = gpu.zeros({5}), y2 = gpu.zeros({4, 5}), m3 = gpu.zeros({3});
  EXPECT_THROW(layernorm_forward(gpu, x, g5, b, 1e-5f, y), Error);
  EXPECT_THROW(layernorm_forward(gpu, x, g, Tensor(), 1e-5f, y), Error);
  EXPECT_THROW(layernorm_forward(gpu, x, g, b, 1e-5f, y2), Error);
  EXPECT_THROW(layernorm_forward(gpu, x, g, b, 1e-5f, y, &m3, &m3), Error);
  Tensor m = gpu.zeros({4});
  EXPECT_THROW(layernorm_backward(gpu, y2, x, g, m, m, &y, nullptr, nullptr), Error);
  EXPECT_THROW(layernorm_backward(gpu, y, x, Tensor(), m, m, nullptr, &g, nullptr), Error);
}

}  // namespace
}  // namespace casg
