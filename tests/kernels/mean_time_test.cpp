#include "kernels/mean_time.hpp"

#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

using test::Guarded;

struct Case {
  int64_t B, T, C;
};
const Case kCases[] = {{1, 1, 1}, {1, 7, 3}, {2, 13, 17}, {3, 1, 64}, {2, 97, 31}, {4, 500, 257}};

TEST(MeanTime, CpuReferenceMatchesNaive) {
  uint32_t seed = 1;
  for (const Case& c : kCases) {
    auto x = test::random_vector(c.B * c.T * c.C, seed++);
    std::vector<float> y(c.B * c.C), want(c.B * c.C, 0.0f);
    mean_time_forward_cpu(x.data(), c.B, c.T, c.C, y.data());
    for (int64_t b = 0; b < c.B; ++b)
      for (int64_t c2 = 0; c2 < c.C; ++c2) {
        double s = 0;
        for (int64_t t = 0; t < c.T; ++t) s += x[(b * c.T + t) * c.C + c2];
        want[b * c.C + c2] = static_cast<float>(s / c.T);
      }
    test::expect_close(y, want, 1e-6, "mean_time cpu vs naive");
  }
}

TEST(MeanTime, ForwardAndBackwardMatchReference) {
  Context gpu = Context::vulkan();
  uint32_t seed = 20;
  for (const Case& c : kCases) {
    auto x = test::random_vector(c.B * c.T * c.C, seed++),
         dy = test::random_vector(c.B * c.C, seed++);
    std::vector<float> y(c.B * c.C), dx(x.size());
    mean_time_forward_cpu(x.data(), c.B, c.T, c.C, y.data());
    mean_time_backward_cpu(dy.data(), c.B, c.T, c.C, dx.data());
    Tensor tx = gpu.from({c.B, c.T, c.C}, x), tdy = gpu.from({c.B, c.C}, dy);
    Guarded gy(gpu, {c.B, c.C}), gdx(gpu, {c.B, c.T, c.C});
    mean_time_forward(gpu, tx, gy.tensor());
    mean_time_backward(gpu, tdy, gdx.tensor());
    const std::string what = "mean_time " + std::to_string(c.T) + "x" + std::to_string(c.C);
    test::expect_close(gy.read(), y, 1e-4, what);
    test::expect_close(gdx.read(), dx, 1e-5, what + " backward");
  }
}

TEST(MeanTime, BackwardIsTheAdjoint) {  // <mean(x), dy> == <x, mean_backward(dy)>, in double
  const Case c{2, 9, 5};
  auto x = test::random_vector(c.B * c.T * c.C, 3), dy = test::random_vector(c.B * c.C, 4);
  std::vector<float> y(c.B * c.C), dx(x.size());
  mean_time_forward_cpu(x.data(), c.B, c.T, c.C, y.data());
  mean_time_backward_cpu(dy.data(), c.B, c.T, c.C, dx.data());
  double lhs = 0, rhs = 0;
  for (size_t i = 0; i < y.size(); ++i) lhs += double(y[i]) * dy[i];
  for (size_t i = 0; i < x.size(); ++i) rhs += double(x[i]) * dx[i];
  EXPECT_NEAR(lhs, rhs, 1e-5 * std::abs(lhs) + 1e-6);
}

TEST(MeanTime, RejectsBadShapes) {
  Context gpu = Context::vulkan();
  Tensor x = gpu.zeros({2, 5, 3}), y = gpu.zeros({2, 3}), wrong = gpu.zeros({2, 5});
  EXPECT_NO_THROW(mean_time_forward(gpu, x, y));
  EXPECT_THROW(mean_time_forward(gpu, x, wrong), Error);
  EXPECT_THROW(mean_time_forward(gpu, y, y), Error);
  EXPECT_THROW(mean_time_backward(gpu, wrong, x), Error);
}

}  // namespace
}  // namespace casg
