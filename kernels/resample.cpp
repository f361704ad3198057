#include "kernels/resample.hpp"

#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "runtime/kernel.hpp"

namespace casg {
namespace {

// shaders/resample.comp's push constants.
struct ResamplePush {
  uint32_t n, Tin, Tout, C, mode;
  float ratio;
  uint32_t num, den;
};

struct Dims {
  int64_t B, T_in, T_out, C;
};

// x_like [.., T_in, C], y_like [.., T_out, C].
Dims check_shapes(const char* op, const Tensor& x, const Tensor& y, double rin, double rout) {
  check(rin > 0 && rout > 0 && std::isfinite(rin) && std::isfinite(rout),
        std::string(op) + ": rates must be positive");
  check(x.rank() == 2 || x.rank() == 3,
        std::string(op) + ": input " + shape_str(x.shape()) + " is not [T, C] or [B, T, C]");
  check(y.rank() == x.rank(), std::string(op) + ": " + shape_str(x.shape()) + " and " +
                                  shape_str(y.shape()) + " differ in rank");
  const bool batched = x.rank() == 3;
  Dims d{batched ? x.dim(0) : 1, x.dim(-2), y.dim(-2), x.dim(-1)};
  check(d.T_in >= 1, std::string(op) + ": empty input time axis");
  Shape want = batched ? Shape{d.B, d.T_out, d.C} : Shape{d.T_out, d.C};
  expect_shape(op, "output", y, want);
  return d;
}

void dispatch(Context& ctx, uint32_t mode, const Tensor& src, Tensor& dst, const Dims& d,
              const ResampleRatio& r) {
  const int64_t n = dst.numel();
  if (n == 0) return;
  check(src.numel() <= INT32_MAX && n <= INT32_MAX, "resample: tensor too large");
  const ResamplePush p{static_cast<uint32_t>(n),
                       static_cast<uint32_t>(d.T_in),
                       static_cast<uint32_t>(d.T_out),
                       static_cast<uint32_t>(d.C),
                       mode,
                       r.ratio,
                       r.num,
                       r.den};
  const uint32_t groups = static_cast<uint32_t>((n + 63) / 64);
  const uint32_t gx = std::min<uint32_t>(groups, 65535), gy = (groups + gx - 1) / gx;
  ctx.sequence().dispatch(ctx.device().kernel("resample"),
                          {vk::in(src.buffer()), vk::out(dst.buffer())}, p, {gx, gy, 1},
                          {3.0 * n, 4.0 * (src.numel() + n)});
}

}  // namespace

ResamplePosition resample_position(int64_t i, const ResampleRatio& r, int64_t T_in) {
  ResamplePosition at;
  if (r.den != 0) {
    const uint32_t q = static_cast<uint32_t>(i) * r.num;
    at.j0 = q / r.den;
    at.w = float(q % r.den) / float(r.den);
    if (at.j0 >= T_in - 1) {
      at.j0 = T_in - 1;
      at.w = 0.0f;
    }
  } else {
    const float u = std::min(float(i) * r.ratio, float(T_in - 1));
    at.j0 = std::min<int64_t>(static_cast<int64_t>(u), T_in - 1);
    at.w = u - float(at.j0);
  }
  at.j1 = std::min<int64_t>(at.j0 + 1, T_in - 1);
  return at;
}

ResampleRatio resample_ratio(double rate_in, double rate_out, int64_t T_out) {
  check(rate_in > 0 && rate_out > 0 && std::isfinite(rate_in) && std::isfinite(rate_out),
        "resample: rates must be positive");
  const double x = rate_in / rate_out;
  ResampleRatio r{static_cast<float>(x), 0, 0};
  // Continued-fraction convergents num/den of x; the first exact one (to 1e-12) is used when
  // (T_out - 1) * num fits 32 bits.
  double rem = x;
  uint64_t p0 = 0, q0 = 1, p1 = 1, q1 = 0;
  for (int it = 0; it < 40; ++it) {
    const double a = std::floor(rem);
    if (a > 4294967295.0) break;
    const uint64_t ai = static_cast<uint64_t>(a);
    const uint64_t p2 = ai * p1 + p0, q2 = ai * q1 + q0;
    if (q2 > 65536 || p2 > 4294967295ull) break;
    p0 = p1;
    q0 = q1;
    p1 = p2;
    q1 = q2;
    if (std::abs(double(p1) / double(q1) - x) <= 1e-12 * x) {
      if (uint64_t(std::max<int64_t>(T_out - 1, 0)) * p1 <= 4294967295ull) {
        r.num = static_cast<uint32_t>(p1);
        r.den = static_cast<uint32_t>(q1);
      }
      break;
    }
    const double f = rem - a;
    if (f < 1e-15) break;
    rem = 1.0 / f;
  }
  return r;
}

int64_t resampled_length(int64_t T_in, double rate_in, double rate_out) {
  check(T_in >= 1 && rate_in > 0 && rate_out > 0, "resampled_length: bad arguments");
  return static_cast<int64_t>(std::floor((T_in - 1) * rate_out / rate_in + 1e-9)) + 1;
}

void resample_forward_cpu(const float* x, int64_t B, int64_t T_in, int64_t T_out, int64_t C,
                          const ResampleRatio& ratio, float* y) {
  for (int64_t b = 0; b < B; ++b)
    for (int64_t i = 0; i < T_out; ++i) {
      const ResamplePosition at = resample_position(i, ratio, T_in);
      const float* a = x + (b * T_in + at.j0) * C;
      const float* e = x + (b * T_in + at.j1) * C;
      float* o = y + (b * T_out + i) * C;
      for (int64_t c = 0; c < C; ++c) o[c] = (1.0f - at.w) * a[c] + at.w * e[c];
    }
}

void resample_backward_cpu(const float* dy, int64_t B, int64_t T_in, int64_t T_out, int64_t C,
                           const ResampleRatio& ratio, float* dx) {
  std::fill(dx, dx + B * T_in * C, 0.0f);
  for (int64_t b = 0; b < B; ++b)
    for (int64_t i = 0; i < T_out; ++i) {
      const ResamplePosition at = resample_position(i, ratio, T_in);
      const float* g = dy + (b * T_out + i) * C;
      float* a = dx + (b * T_in + at.j0) * C;
      float* e = dx + (b * T_in + at.j1) * C;
      for (int64_t c = 0; c < C; ++c) {
        a[c] += (1.0f - at.w) * g[c];
        e[c] += at.w * g[c];
      }
    }
}

void resample_forward(Context& ctx, const Tensor& x, double rate_in, double rate_out, Tensor& y) {
  const Dims d = check_shapes("resample", x, y, rate_in, rate_out);
  const ResampleRatio ratio = resample_ratio(rate_in, rate_out, d.T_out);
  if (ctx.is_cpu())
    return resample_forward_cpu(x.data(), d.B, d.T_in, d.T_out, d.C, ratio, y.data());
  dispatch(ctx, 0, x, y, d, ratio);
}

void resample_backward(Context& ctx, const Tensor& dy, double rate_in, double rate_out,
                       Tensor& dx) {
  const Dims d = check_shapes("resample_backward", dx, dy, rate_in, rate_out);
  const ResampleRatio ratio = resample_ratio(rate_in, rate_out, d.T_out);
  if (ctx.is_cpu())
    return resample_backward_cpu(dy.data(), d.B, d.T_in, d.T_out, d.C, ratio, dx.data());
  dispatch(ctx, 1, dy, dx, d, ratio);
}

}  // namespace casg
