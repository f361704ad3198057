#pragma once
// Shared by every kernel test: seeded random inputs, the relative error ‖a − b‖ / ‖b‖, and
// outputs surrounded by guard regions that must come back untouched.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <ostream>
#include <random>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "kernels/context.hpp"
#include "kernels/variants.hpp"
#include "kernels/weight_format.hpp"

namespace casg::test {

inline std::vector<float> random_vector(size_t n, uint32_t seed, float lo = -1.0f,
                                        float hi = 1.0f) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> dist(lo, hi);
  std::vector<float> v(n);
  for (auto& x : v) x = dist(rng);
  return v;
}

// Random weights for the packed formats (kernels/weight_format.hpp): a few blocks far louder
// than the rest (per-block scales must follow them) and one block of zeros (scale 0).
inline std::vector<float> quantizable_weights(int64_t rows, int64_t cols, uint32_t seed) {
  auto w = random_vector(static_cast<size_t>(rows * cols), seed);
  for (size_t i = 0; i < w.size(); i += 7 * kQ8Block) w[i] *= 40.0f;
  if (w.size() >= 2 * kQ8Block) std::fill(w.begin() + kQ8Block, w.begin() + 2 * kQ8Block, 0.0f);
  return w;
}

inline double relative_error(const std::vector<float>& got, const std::vector<float>& want) {
  double num = 0, den = 0;
  for (size_t i = 0; i < want.size(); ++i) {
    num += (double(got[i]) - want[i]) * (double(got[i]) - want[i]);
    den += double(want[i]) * want[i];
  }
  return den > 0 ? std::sqrt(num / den) : std::sqrt(num);
}

inline bool has_nan(const std::vector<float>& v) {
  for (float x : v)
    if (!std::isfinite(x)) return true;
  return false;
}

// d loss / d v[i] for every i by central differences in double: the backward passes' check.
inline std::vector<float> central_differences(std::vector<double>& v,
                                              const std::function<double()>& loss,
                                              double h = 1e-6) {
  std::vector<float> g(v.size());
  for (size_t i = 0; i < v.size(); ++i) {
    const double v0 = v[i];
    v[i] = v0 + h;
    const double lp = loss();
    v[i] = v0 - h;
    const double lm = loss();
    v[i] = v0;
    g[i] = static_cast<float>((lp - lm) / (2 * h));
  }
  return g;
}

// The message of the casg::Error that f throws, or "no error".
inline std::string error_message(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

// A Vulkan output tensor with kGuard sentinel floats on each side inside one allocation.
class Guarded {
 public:
  static constexpr int64_t kGuard = 64;  // 256 bytes: keeps the view aligned on any device
  static constexpr float kSentinel = -7.77e7f;

  Guarded(Context& ctx, Shape shape, const std::vector<float>& init = {}) : ctx_(ctx) {
    n_ = shape_numel(shape);
    std::vector<float> backing(static_cast<size_t>(n_ + 2 * kGuard), kSentinel);
    for (size_t i = 0; i < init.size(); ++i) backing[kGuard + i] = init[i];
    backing_ = ctx.from({n_ + 2 * kGuard}, backing);
    if (ctx.is_cpu()) {
      tensor_ = ctx.from(shape, backing.data() + kGuard);
    } else {
      tensor_ =
          Tensor::device(shape, backing_.buffer().view(kGuard * 4, static_cast<size_t>(n_) * 4));
    }
  }
  Tensor& tensor() { return tensor_; }
  // The values, after checking both guard regions (a failure names the first bad index).
  std::vector<float> read() {
    if (ctx_.is_cpu()) return ctx_.read(tensor_);
    std::vector<float> all = ctx_.read(backing_);
    for (int64_t i = 0; i < kGuard; ++i) {
      EXPECT_EQ(all[i], kSentinel) << "write before the output at -" << (kGuard - i);
      EXPECT_EQ(all[kGuard + n_ + i], kSentinel) << "write past the output at +" << i;
    }
    return std::vector<float>(all.begin() + kGuard, all.begin() + kGuard + n_);
  }

 private:
  Context& ctx_;
  int64_t n_ = 0;
  Tensor backing_, tensor_;
};

// Expect the Vulkan result within `tol` relative error of the reference, and finite.
inline void expect_close(const std::vector<float>& got, const std::vector<float>& want, double tol,
                         const std::string& what) {
  ASSERT_EQ(got.size(), want.size()) << what;
  EXPECT_FALSE(has_nan(got)) << what << ": NaN or Inf in the output";
  EXPECT_FALSE(has_nan(want)) << what << ": NaN or Inf in the reference";
  EXPECT_LE(relative_error(got, want), tol) << what;
}

// Kernel variants every product test runs on (kernels/variants.hpp): each GEMM family, storage
// and texel loads, tiles from one row and one vec4 group to the tuner's widest, GEMV workgroups
// of 1 to 8 outputs.
struct NamedVariants {
  std::string id, name;  // id: a test-name suffix
  KernelVariants variants;
};
inline void PrintTo(const NamedVariants& v, std::ostream* os) { *os << v.name; }

inline std::vector<NamedVariants> variant_matrix() {
  const auto make = [](std::string id, GemmVariant g, GemvVariant v) {
    KernelVariants kv;
    kv.gemm = g;
    for (auto& by_bucket : kv.gemv) by_bucket.fill(v);
    return NamedVariants{std::move(id), g.name() + ", gemv " + v.name(), kv};
  };
  using F = GemmFamily;
  return {make("storage16x4", {F::register_tiles, false, 16, 4}, {false, 8}),
          make("texels4x16", {F::register_tiles, true, 4, 16}, {true, 4}),
          make("storage1x1", {F::register_tiles, false, 1, 1}, {false, 1}),
          make("texels1x1", {F::register_tiles, true, 1, 1}, {true, 1}),
          make("tiled", {F::shared_tiles, false, 16, 4}, {true, 8})};
}

}  // namespace casg::test
