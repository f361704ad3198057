#include "kernels/resample.hpp"

#include <algorithm>
#include <cmath>

#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

using test::Guarded;

// np.interp(t_out, t_in, x) per channel, with t_in = j / rate_in, t_out = i / rate_out, in double.
std::vector<double> np_interp(const std::vector<double>& x, int64_t B, int64_t Tin, int64_t Tout,
                              int64_t C, double rin, double rout) {
  std::vector<double> y(static_cast<size_t>(B * Tout * C));
  for (int64_t b = 0; b < B; ++b)
    for (int64_t i = 0; i < Tout; ++i) {
      const double t = i / rout;
      for (int64_t c = 0; c < C; ++c) {
        auto at = [&](int64_t j) { return x[(b * Tin + j) * C + c]; };
        double v;
        if (t <= 0) {
          v = at(0);
        } else if (t >= (Tin - 1) / rin) {
          v = at(Tin - 1);
        } else {
          int64_t j = 0;  // the interval [j, j + 1] with t_in[j] <= t < t_in[j + 1], by search
          while ((j + 1) / rin <= t) ++j;
          const double t0 = j / rin, t1 = (j + 1) / rin;
          v = at(j) + (at(j + 1) - at(j)) * (t - t0) / (t1 - t0);
        }
        y[(b * Tout + i) * C + c] = v;
      }
    }
  return y;
}

struct Case {
  int64_t B, Tin, Tout, C;
  double rin, rout;
};
const Case kCases[] = {
    {1, 1, 1, 1, 50, 30},      {1, 1, 5, 3, 50, 30},
    {1, 7, 1, 2, 80, 30},      {1, 10, 6, 3, 50, 30},
    {2, 17, 7, 5, 80, 30},     {1, 13, 40, 4, 30, 80},  // upsampling
    {3, 31, 19, 7, 50, 30},    {1, 20, 30, 2, 50, 30},  // past the end: clamped
    {1, 5, 5, 9, 30, 30},      {2, 400, 240, 257, 50, 30},
    {1, 800, 300, 80, 80, 30}, {2, 60, 35, 3, 50, 10 * M_PI},  // no exact fraction: the float path
};

TEST(Resample, CpuReferenceMatchesNpInterp) {
  uint32_t seed = 1;
  for (const Case& c : kCases) {
    auto x = test::random_vector(c.B * c.Tin * c.C, seed++);
    std::vector<float> y(c.B * c.Tout * c.C);
    resample_forward_cpu(x.data(), c.B, c.Tin, c.Tout, c.C, resample_ratio(c.rin, c.rout, c.Tout),
                         y.data());
    auto want = np_interp({x.begin(), x.end()}, c.B, c.Tin, c.Tout, c.C, c.rin, c.rout);
    test::expect_close(y, {want.begin(), want.end()}, 1e-5,
                       "resample cpu vs np.interp Tin" + std::to_string(c.Tin));
  }
}

TEST(Resample, KnownValues) {  // 50 fps -> 30 fps: output 1 at t = 1/30 s = input 5/3
  Context cpu = Context::cpu();
  Tensor x = cpu.from({4, 1}, {0.0f, 3.0f, 6.0f, 9.0f}), y = cpu.zeros({4, 1});
  resample_forward(cpu, x, 50, 30, y);
  const auto v = cpu.read(y);
  EXPECT_NEAR(v[0], 0.0f, 1e-6f);
  EXPECT_NEAR(v[1], 5.0f, 1e-5f);
  EXPECT_NEAR(v[2], 9.0f, 1e-5f);  // u = 10/3 > 3: the last frame
  EXPECT_NEAR(v[3], 9.0f, 1e-6f);
  EXPECT_EQ(resampled_length(4, 50, 30), 2);     // t = 0, 1/30 within [0, 3/50]
  EXPECT_EQ(resampled_length(100, 50, 30), 60);  // (99 * 3/5) = 59.4
  EXPECT_EQ(resampled_length(6, 50, 30), 4);     // 5 * 3/5 = 3 exactly
}

TEST(Resample, ForwardAndBackwardMatchReference) {
  Context gpu = Context::vulkan();
  uint32_t seed = 50;
  for (const Case& c : kCases) {
    const ResampleRatio ratio = resample_ratio(c.rin, c.rout, c.Tout);
    auto x = test::random_vector(c.B * c.Tin * c.C, seed++);
    auto dy = test::random_vector(c.B * c.Tout * c.C, seed++);
    std::vector<float> y(dy.size()), dx(x.size());
    resample_forward_cpu(x.data(), c.B, c.Tin, c.Tout, c.C, ratio, y.data());
    resample_backward_cpu(dy.data(), c.B, c.Tin, c.Tout, c.C, ratio, dx.data());
    const bool batched = c.B > 1;
    auto shape = [&](int64_t T) { return batched ? Shape{c.B, T, c.C} : Shape{T, c.C}; };
    Tensor tx = gpu.from(shape(c.Tin), x), tdy = gpu.from(shape(c.Tout), dy);
    Guarded gy(gpu, shape(c.Tout)), gdx(gpu, shape(c.Tin));
    resample_forward(gpu, tx, c.rin, c.rout, gy.tensor());
    resample_backward(gpu, tdy, c.rin, c.rout, gdx.tensor());
    const std::string what = "resample " + std::to_string(c.Tin) + "->" + std::to_string(c.Tout);
    test::expect_close(gy.read(), y, 1e-5, what);
    test::expect_close(gdx.read(), dx, 1e-5, what + " backward");
  }
}

TEST(Resample, BackwardMatchesFiniteDifferences) {
  // The forward is linear in x, so central differences of L = <y, r> are exact up to rounding.
  for (const Case& c :
       {Case{1, 7, 5, 2, 50, 30}, Case{2, 5, 11, 1, 30, 80}, Case{1, 4, 9, 1, 50, 30}}) {
    const ResampleRatio ratio = resample_ratio(c.rin, c.rout, c.Tout);
    auto x = test::random_vector(c.B * c.Tin * c.C, 9),
         r = test::random_vector(c.B * c.Tout * c.C, 10);
    std::vector<float> dx(x.size()), fd(x.size());
    resample_backward_cpu(r.data(), c.B, c.Tin, c.Tout, c.C, ratio, dx.data());
    std::vector<double> xd(x.begin(), x.end());
    for (size_t i = 0; i < xd.size(); ++i) {
      double l[2];
      for (int s = 0; s < 2; ++s) {
        xd[i] = x[i] + (s ? -1e-3 : 1e-3);
        auto y = np_interp(xd, c.B, c.Tin, c.Tout, c.C, c.rin, c.rout);
        l[s] = 0;
        for (size_t k = 0; k < y.size(); ++k) l[s] += y[k] * r[k];
      }
      xd[i] = x[i];
      fd[i] = static_cast<float>((l[0] - l[1]) / 2e-3);
    }
    test::expect_close(dx, fd, 1e-5, "resample dx vs finite differences");
  }
}

TEST(Resample, RatioAsFraction) {
  EXPECT_EQ(resample_ratio(50, 30, 1000).num, 5u);
  EXPECT_EQ(resample_ratio(50, 30, 1000).den, 3u);
  EXPECT_EQ(resample_ratio(80, 30, 1000).num, 8u);
  EXPECT_EQ(resample_ratio(16000.0 / 320, 30, 1000).den, 3u);
  EXPECT_EQ(resample_ratio(50, 29.97, 1000).den, 2997u);   // 5000 / 2997
  EXPECT_EQ(resample_ratio(50, 10 * M_PI, 1000).den, 0u);  // no fraction: the float path
  EXPECT_EQ(resample_ratio(50, 29.97, 2000000).den, 0u);   // i * num would overflow
}

// The position rule itself: exact splits on a fraction, the float path without one, and the
// clamp onto the last input frame.
TEST(Resample, PositionsOfOutputFrames) {
  const auto expect_at = [](const ResamplePosition& at, int64_t j0, int64_t j1, float w) {
    EXPECT_EQ(at.j0, j0);
    EXPECT_EQ(at.j1, j1);
    EXPECT_FLOAT_EQ(at.w, w);
  };
  const ResampleRatio exact = resample_ratio(80, 30, 100);  // u = 8i/3
  expect_at(resample_position(0, exact, 20), 0, 1, 0.0f);
  expect_at(resample_position(1, exact, 20), 2, 3, 2.0f / 3);
  expect_at(resample_position(3, exact, 20), 8, 9, 0.0f);
  expect_at(resample_position(7, exact, 20), 18, 19, 2.0f / 3);
  expect_at(resample_position(8, exact, 20), 19, 19, 0.0f);          // u = 21.3 past the end
  expect_at(resample_position(5, exact, 1), 0, 0, 0.0f);             // one input frame
  const ResampleRatio inexact = resample_ratio(50, 10 * M_PI, 100);  // u = 1.5915 i
  ASSERT_EQ(inexact.den, 0u);
  const ResamplePosition at = resample_position(2, inexact, 20);
  EXPECT_EQ(at.j0, 3);
  EXPECT_EQ(at.j1, 4);
  EXPECT_NEAR(at.w, 2 * 5 / M_PI - 3, 1e-5);
  expect_at(resample_position(50, inexact, 20), 19, 19, 0.0f);
}

TEST(Resample, RejectsBadShapes) {
  Context gpu = Context::vulkan();
  Tensor x = gpu.zeros({10, 4}), y = gpu.zeros({6, 4}), wrong = gpu.zeros({6, 3});
  EXPECT_NO_THROW(resample_forward(gpu, x, 50, 30, y));
  EXPECT_THROW(resample_forward(gpu, x, 50, 30, wrong), Error);
  EXPECT_THROW(resample_forward(gpu, x, 0, 30, y), Error);
  Tensor b3 = gpu.zeros({1, 6, 4});
  EXPECT_THROW(resample_forward(gpu, x, 50, 30, b3), Error);
  EXPECT_THROW(resample_backward(gpu, wrong, 50, 30, x), Error);
}

}  // namespace
}  // namespace casg
