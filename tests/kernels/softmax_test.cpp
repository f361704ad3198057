#include "kernels/softmax.hpp"

#include <cmath>

#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

using test::Guarded;

// Textbook softmax in double without max subtraction (fine for inputs in [-3, 3]).
std::vector<double> naive_softmax(const std::vector<double>& x, int64_t rows, int64_t D) {
  std::vector<double> y(x.size());
  for (int64_t r = 0; r < rows; ++r) {
    double s = 0;
    for (int64_t i = 0; i < D; ++i) s += std::exp(x[r * D + i]);
    for (int64_t i = 0; i < D; ++i) y[r * D + i] = std::exp(x[r * D + i]) / s;
  }
  return y;
}

const std::pair<int64_t, int64_t> kShapes[] = {{1, 1},  {1, 7},    {3, 13},   {17, 64},
                                               {5, 97}, {31, 130}, {2, 1031}, {256, 500}};

TEST(Softmax, CpuReferenceMatchesNaive) {
  uint32_t seed = 1;
  for (auto [rows, D] : kShapes) {
    auto x = test::random_vector(rows * D, seed++, -3, 3);
    std::vector<float> y(x.size());
    softmax_forward_cpu(x.data(), rows, D, y.data());
    auto want = naive_softmax({x.begin(), x.end()}, rows, D);
    test::expect_close(y, {want.begin(), want.end()}, 1e-5, "softmax cpu vs naive");
  }
}

TEST(Softmax, ForwardMatchesReference) {
  Context gpu = Context::vulkan();
  uint32_t seed = 30;
  for (auto [rows, D] : kShapes) {
    auto x = test::random_vector(rows * D, seed++, -8, 8);
    std::vector<float> want(x.size());
    softmax_forward_cpu(x.data(), rows, D, want.data());
    Tensor tx = gpu.from({rows, D}, x);
    Guarded y(gpu, {rows, D});
    softmax_forward(gpu, tx, y.tensor());
    test::expect_close(y.read(), want, 1e-5,
                       "softmax " + std::to_string(rows) + "x" + std::to_string(D));
  }
}

TEST(Softmax, LargeLogitsStayFinite) {  // needs the max subtraction
  Context gpu = Context::vulkan();
  std::vector<float> x = {1000.0f, 999.0f, -1000.0f, 0.0f, 88.0f, 89.0f, 90.0f, -90.0f};
  std::vector<float> want(x.size());
  softmax_forward_cpu(x.data(), 2, 4, want.data());
  Tensor tx = gpu.from({2, 4}, x);
  Guarded y(gpu, {2, 4});
  softmax_forward(gpu, tx, y.tensor());
  test::expect_close(y.read(), want, 1e-5, "softmax large logits");
}

TEST(Softmax, BackwardCpuMatchesFiniteDifferences) {
  const int64_t rows = 3, D = 6;
  auto x = test::random_vector(rows * D, 5, -2, 2), r = test::random_vector(rows * D, 6);
  std::vector<float> y(x.size()), dx(x.size());
  softmax_forward_cpu(x.data(), rows, D, y.data());
  softmax_backward_cpu(y.data(), r.data(), rows, D, dx.data());
  std::vector<double> xd(x.begin(), x.end());
  std::vector<float> fd(x.size());
  for (size_t i = 0; i < xd.size(); ++i) {
    const double v0 = xd[i], h = 1e-5;
    double l[2];
    for (int s = 0; s < 2; ++s) {
      xd[i] = v0 + (s ? -h : h);
      auto yy = naive_softmax(xd, rows, D);
      l[s] = 0;
      for (size_t k = 0; k < yy.size(); ++k) l[s] += yy[k] * r[k];
    }
    xd[i] = v0;
    fd[i] = static_cast<float>((l[0] - l[1]) / (2 * h));
  }
  test::expect_close(dx, fd, 1e-4, "softmax dx vs finite differences");
}

TEST(Softmax, BackwardMatchesReference) {
  Context gpu = Context::vulkan();
  uint32_t seed = 60;
  for (auto [rows, D] : kShapes) {
    auto x = test::random_vector(rows * D, seed++, -3, 3),
         dy = test::random_vector(rows * D, seed++);
    std::vector<float> y(x.size()), want(x.size());
    softmax_forward_cpu(x.data(), rows, D, y.data());
    softmax_backward_cpu(y.data(), dy.data(), rows, D, want.data());
    Tensor ty = gpu.from({rows, D}, y), tdy = gpu.from({rows, D}, dy);
    Guarded dx(gpu, {rows, D});
    softmax_backward(gpu, ty, tdy, dx.tensor());
    test::expect_close(dx.read(), want, 1e-4,
                       "softmax backward " + std::to_string(rows) + "x" + std::to_string(D));
  }
}

TEST(Softmax, RejectsBadShapes) {
  Context gpu = Context::vulkan();
  Tensor x = gpu.zeros({3, 4}), y = gpu.zeros({4, 3}), e = gpu.zeros({3, 0});
  EXPECT_THROW(softmax_forward(gpu, x, y), Error);
  EXPECT_THROW(softmax_forward(gpu, e, e), Error);
  EXPECT_THROW(softmax_backward(gpu, x, y, x), Error);
}

}  // namespace
}  // namespace casg
