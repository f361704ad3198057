#include "kernels/groupnorm.hpp"

#include <cmath>

#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

using test::Guarded;

// PyTorch's definition: per (b, group) mean/var over the group's channels and time, in double.
std::vector<float> naive_groupnorm(const std::vector<float>& x, const std::vector<float>& g,
                                   const std::vector<float>& b, int64_t B, int64_t C, int64_t T,
                                   int64_t G, double eps) {
  std::vector<float> y(x.size());
  const int64_t cg = C / G;
  for (int64_t n = 0; n < B; ++n)
    for (int64_t grp = 0; grp < G; ++grp) {
      double s = 0, s2 = 0;
      for (int64_t c = grp * cg; c < (grp + 1) * cg; ++c)
        for (int64_t t = 0; t < T; ++t) {
          const double v = x[(n * C + c) * T + t];
          s += v;
          s2 += v * v;
        }
      const double cnt = double(cg * T), mu = s / cnt, var = s2 / cnt - mu * mu;
      for (int64_t c = grp * cg; c < (grp + 1) * cg; ++c)
        for (int64_t t = 0; t < T; ++t) {
          const int64_t i = (n * C + c) * T + t;
          double o = (x[i] - mu) / std::sqrt(var + eps);
          if (!g.empty()) o = o * g[c] + b[c];
          y[i] = static_cast<float>(o);
        }
    }
  return y;
}

struct GnCase {
  int64_t B, C, T, G;
};
const GnCase kCases[] = {{1, 1, 1, 1},  {1, 4, 7, 2},   {2, 6, 13, 3},     {3, 12, 5, 12},
                         {2, 9, 31, 1}, {1, 16, 97, 4}, {1, 512, 160, 512}};

TEST(GroupNorm, CpuReferenceMatchesNaive) {
  uint32_t seed = 1;
  for (const auto& c : kCases) {
    auto x = test::random_vector(c.B * c.C * c.T, seed++, -1, 2);
    auto g = test::random_vector(c.C, seed++), b = test::random_vector(c.C, seed++);
    std::vector<float> y(x.size());
    groupnorm_forward_cpu(x.data(), g.data(), b.data(), c.B, c.C, c.T, c.G, 1e-5f, y.data());
    test::expect_close(y, naive_groupnorm(x, g, b, c.B, c.C, c.T, c.G, 1e-5), 1e-5,
                       "groupnorm cpu vs naive");
  }
}

TEST(GroupNorm, ForwardMatchesReference) {
  Context gpu = Context::vulkan();
  uint32_t seed = 40;
  for (bool affine : {true, false})
    for (const auto& c : kCases) {
      auto x = test::random_vector(c.B * c.C * c.T, seed++, -1, 2);
      auto g = test::random_vector(c.C, seed++), b = test::random_vector(c.C, seed++);
      std::vector<float> want(x.size());
      groupnorm_forward_cpu(x.data(), affine ? g.data() : nullptr, affine ? b.data() : nullptr, c.B,
                            c.C, c.T, c.G, 1e-5f, want.data());
      Tensor tx = gpu.from({c.B, c.C, c.T}, x);
      Tensor tg = affine ? gpu.from({c.C}, g) : Tensor(),
             tb = affine ? gpu.from({c.C}, b) : Tensor();
      Guarded y(gpu, {c.B, c.C, c.T});
      groupnorm_forward(gpu, tx, c.G, tg, tb, 1e-5f, y.tensor());
      test::expect_close(y.read(), want, 1e-4,
                         "groupnorm C" + std::to_string(c.C) + " T" + std::to_string(c.T) + " G" +
                             std::to_string(c.G));
    }
}

TEST(GroupNorm, RejectsBadShapes) {
  Context gpu = Context::vulkan();
  Tensor x = gpu.zeros({2, 6, 5}), y = gpu.zeros({2, 6, 5}), g = gpu.zeros({6});
  EXPECT_NO_THROW(groupnorm_forward(gpu, x, 3, g, g, 1e-5f, y));
  EXPECT_THROW(groupnorm_forward(gpu, x, 4, g, g, 1e-5f, y), Error);  // 4 does not divide 6
  Tensor g3 = gpu.zeros({3}), y2 = gpu.zeros({2, 6, 4}), flat = gpu.zeros({6, 5});
  EXPECT_THROW(groupnorm_forward(gpu, x, 3, g3, g3, 1e-5f, y), Error);
  EXPECT_THROW(groupnorm_forward(gpu, x, 3, g, g, 1e-5f, y2), Error);
  EXPECT_THROW(groupnorm_forward(gpu, flat, 3, g, g, 1e-5f, flat), Error);
}

}  // namespace
}  // namespace casg
