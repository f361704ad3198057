#include "kernels/groupnorm.hpp"

#include <cmath>

#include "core/error.hpp"
#include "kernels/layernorm.hpp"

namespace casg {

void groupnorm_forward_cpu(const float* x, const float* gamma, const float* beta, int64_t B,
                           int64_t C, int64_t T, int64_t groups, float eps, float* y) {
  const int64_t cg = C / groups, n = cg * T;
  for (int64_t b = 0; b < B; ++b)
    for (int64_t g = 0; g < groups; ++g) {
      const int64_t base = (b * C + g * cg) * T;
      double s = 0;
      for (int64_t i = 0; i < n; ++i) s += x[base + i];
      const double mu = s / n;
      double v = 0;
      for (int64_t i = 0; i < n; ++i) v += (x[base + i] - mu) * (x[base + i] - mu);
      const double rs = 1.0 / std::sqrt(v / n + eps);
      for (int64_t i = 0; i < n; ++i) {
        double o = (x[base + i] - mu) * rs;
        if (gamma) {
          const int64_t c = g * cg + i / T;
          o = o * gamma[c] + beta[c];
        }
        y[base + i] = static_cast<float>(o);
      }
    }
}

void groupnorm_forward(Context& ctx, const Tensor& x, int64_t groups, const Tensor& gamma,
                       const Tensor& beta, float eps, Tensor& y) {
  check(x.rank() == 3, "groupnorm: input " + shape_str(x.shape()) + " is not [B, C, T]");
  const int64_t B = x.dim(0), C = x.dim(1), T = x.dim(2);
  check(groups >= 1 && C % groups == 0, "groupnorm: " + std::to_string(groups) +
                                            " groups do not divide " + std::to_string(C) +
                                            " channels");
  check(T >= 1, "groupnorm: empty time axis");
  expect_shape("groupnorm", "output", y, x.shape());
  detail::expect_affine("groupnorm", gamma, beta, C);
  if (ctx.is_cpu()) {
    groupnorm_forward_cpu(x.data(), gamma.empty() ? nullptr : gamma.data(),
                          beta.empty() ? nullptr : beta.data(), B, C, T, groups, eps, y.data());
    return;
  }
  const int64_t cg = C / groups;
  detail::norm_rows(ctx, x, gamma, beta, eps, B * groups, cg * T, groups, cg, T, y, nullptr,
                    nullptr);
}

}  // namespace casg
