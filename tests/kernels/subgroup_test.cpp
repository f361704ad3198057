// The subgroup kernels at lane counts other than the one this machine runs (issue 15): shapes
// around 32, 64 and 128 (±1, so a tile or a lane is left part-full, and primes), and data laid
// out so that a kernel assuming a smaller subgroup, or losing lanes past 64, would show it.
// lavapipe runs them at 8 lanes here, and at 16 in the KernelsAtSubgroup16 ctest entry
// (tests/CMakeLists.txt), whose lane count the gate below checks.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "kernels/attention.hpp"
#include "kernels/conv1d.hpp"
#include "kernels/gemm.hpp"
#include "kernels/groupnorm.hpp"
#include "kernels/layernorm.hpp"
#include "kernels/softmax.hpp"
#include "kernels/vq.hpp"
#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

using test::Guarded;

// CASG_EXPECT_SUBGROUP=<lanes> (set by the KernelsAtSubgroup16 entry): the whole binary exits
// 77 (skipped) unless the device is lavapipe, and 1 unless it runs that many lanes.
class LaneCountGate : public testing::Environment {
 public:
  void SetUp() override {
    const char* want = std::getenv("CASG_EXPECT_SUBGROUP");
    if (!want || !*want) return;
    vk::Device& dev = vk::Device::get();
    if (dev.info().name.find("llvmpipe") == std::string::npos) {
      std::fprintf(stderr, "CASG_EXPECT_SUBGROUP: %s is not lavapipe, skipping\n",
                   dev.info().name.c_str());
      std::exit(77);
    }
    if (std::to_string(dev.subgroup_lanes()) != want) {
      std::fprintf(stderr,
                   "CASG_EXPECT_SUBGROUP=%s but lavapipe runs %u lanes "
                   "(LP_NATIVE_VECTOR_WIDTH is 32 x lanes)\n",
                   want, dev.subgroup_lanes());
      std::exit(1);
    }
  }
};
[[maybe_unused]] const testing::Environment* const kGate =
    testing::AddGlobalTestEnvironment(new LaneCountGate);

// Widths either side of the lane counts 32, 64 and 128, and of twice 128.
const int64_t kWidths[] = {1, 31, 33, 63, 65, 127, 129, 257};

std::string shape_name(const char* op, std::initializer_list<int64_t> dims) {
  std::string s = op;
  for (int64_t d : dims) s += " " + std::to_string(d);
  return s;
}

// Random rows whose largest value sits at the last element and at 64 and 128: a reduction that
// dropped lanes or the tail would miss it (and the mean offset makes a dropped lane visible).
std::vector<float> peaked_rows(int64_t rows, int64_t D, uint32_t seed) {
  std::vector<float> x = test::random_vector(rows * D, seed, 2.0f, 4.0f);
  for (int64_t r = 0; r < rows; ++r)
    for (int64_t i : {D - 1, int64_t(64), int64_t(128)})
      if (i < D) x[r * D + i] = 9.0f + float(r % 3);
  return x;
}

TEST(Subgroup, SoftmaxRowsAroundLaneCounts) {
  Context gpu = Context::vulkan();
  uint32_t seed = 1;
  for (int64_t D : kWidths)
    for (int64_t rows : {1, 7}) {
      const auto x = peaked_rows(rows, D, seed++), dy = test::random_vector(rows * D, seed++);
      std::vector<float> y(x.size()), dx(x.size());
      softmax_forward_cpu(x.data(), rows, D, y.data());
      softmax_backward_cpu(y.data(), dy.data(), rows, D, dx.data());
      // Inputs are named: a dispatch is only recorded, and must find its buffers alive later.
      Tensor tx = gpu.from({rows, D}, x), ty = gpu.from({rows, D}, y),
             tdy = gpu.from({rows, D}, dy);
      Guarded gy(gpu, {rows, D}), gdx(gpu, {rows, D});
      softmax_forward(gpu, tx, gy.tensor());
      softmax_backward(gpu, ty, tdy, gdx.tensor());
      test::expect_close(gy.read(), y, 1e-5, shape_name("softmax", {rows, D}));
      test::expect_close(gdx.read(), dx, 1e-4, shape_name("softmax backward", {rows, D}));
    }
}

TEST(Subgroup, LayerNormRowsAroundLaneCounts) {
  Context gpu = Context::vulkan();
  uint32_t seed = 100;
  for (int64_t D : kWidths)
    for (int64_t rows : {1, 5}) {
      const auto x = peaked_rows(rows, D, seed++), dy = test::random_vector(rows * D, seed++);
      const auto g = test::random_vector(D, seed++), b = test::random_vector(D, seed++);
      std::vector<float> y(x.size()), mean(rows), rstd(rows), dx(x.size()), dg(D, 0.0f),
          db(D, 0.0f);
      layernorm_forward_cpu(x.data(), g.data(), b.data(), 1e-5f, rows, D, y.data(), mean.data(),
                            rstd.data());
      layernorm_backward_cpu(dy.data(), x.data(), g.data(), mean.data(), rstd.data(), rows, D,
                             dx.data(), dg.data(), db.data());
      Tensor tx = gpu.from({rows, D}, x), tg = gpu.from({D}, g), tb = gpu.from({D}, b);
      Guarded gy(gpu, {rows, D}), gmean(gpu, {rows}), grstd(gpu, {rows});
      layernorm_forward(gpu, tx, tg, tb, 1e-5f, gy.tensor(), &gmean.tensor(), &grstd.tensor());
      const std::string what = shape_name("layernorm", {rows, D});
      test::expect_close(gy.read(), y, 1e-4, what);
      test::expect_close(gmean.read(), mean, 1e-5, what + " mean");
      test::expect_close(grstd.read(), rstd, 1e-4, what + " rstd");
      Guarded gdx(gpu, {rows, D}), gdg(gpu, {D}, std::vector<float>(D, 0.0f)),
          gdb(gpu, {D}, std::vector<float>(D, 0.0f));
      Tensor tdy = gpu.from({rows, D}, dy), tmean = gpu.from({rows}, mean),
             trstd = gpu.from({rows}, rstd);
      layernorm_backward(gpu, tdy, tx, tg, tmean, trstd, &gdx.tensor(), &gdg.tensor(),
                         &gdb.tensor());
      test::expect_close(gdx.read(), dx, 1e-4, what + " dx");
      test::expect_close(gdg.read(), dg, 1e-4, what + " dgamma");
      test::expect_close(gdb.read(), db, 1e-4, what + " dbeta");
    }
}

// A row of D = lanes ones: every lane holds one element, so the mean is exactly 1 and the
// variance 0 however the subgroup adds. The cheapest test that the driver's subgroupAdd adds all
// its lanes (lavapipe above 512-bit vectors adds 16: docs/BENCHMARKS.md).
TEST(Subgroup, ConstantRowOfOneElementPerLane) {
  Context gpu = Context::vulkan();
  const int64_t D = gpu.device().subgroup_lanes();
  Tensor ones = gpu.from({1, D}, std::vector<float>(D, 1.0f));
  Guarded y(gpu, {1, D}), mean(gpu, {1}), rstd(gpu, {1});
  layernorm_forward(gpu, ones, Tensor(), Tensor(), 1.0f, y.tensor(), &mean.tensor(),
                    &rstd.tensor());
  EXPECT_EQ(mean.read()[0], 1.0f) << D << " lanes";
  EXPECT_EQ(rstd.read()[0], 1.0f) << D << " lanes";
  EXPECT_EQ(y.read(), std::vector<float>(D, 0.0f)) << D << " lanes";
}

// GroupNorm rows are Cg*T long and index gamma by i / T: T around the lane counts.
TEST(Subgroup, GroupNormRowsAroundLaneCounts) {
  Context gpu = Context::vulkan();
  uint32_t seed = 200;
  for (int64_t T : {1, 63, 65, 129})
    for (auto [C, groups] : {std::pair<int64_t, int64_t>{4, 2}, {3, 3}}) {
      const auto x = peaked_rows(2 * C, T, seed++);
      const auto g = test::random_vector(C, seed++), b = test::random_vector(C, seed++);
      std::vector<float> want(x.size());
      groupnorm_forward_cpu(x.data(), g.data(), b.data(), 2, C, T, groups, 1e-5f, want.data());
      Tensor tx = gpu.from({2, C, T}, x), tg = gpu.from({C}, g), tb = gpu.from({C}, b);
      Guarded y(gpu, {2, C, T});
      groupnorm_forward(gpu, tx, groups, tg, tb, 1e-5f, y.tensor());
      test::expect_close(y.read(), want, 1e-4, shape_name("groupnorm", {C, T, groups}));
    }
}

// Exact nearest-code search on small integers: distances are exact in float, so every tie is
// real and must go to the lowest index. Row i copies code base(i), which also appears `gap`
// codes later for gaps of 1, 63..65, 127..129 and 255..257: at 64 lanes codes 64 apart share a
// lane, 128 apart the next tile column, 256 apart the next tile (TN = 4); at 128 lanes, 128 and
// 256. The copies come before and after the base, so the lowest index is not always the first
// the kernel meets in a lane.
TEST(Subgroup, VqTiesAcrossLaneAndTileDistances) {
  const int64_t gaps[] = {1, 63, 64, 65, 127, 128, 129, 255, 256, 257};
  for (auto [K, D] : {std::pair<int64_t, int64_t>{389, 5}, {521, 65}, {400, 129}}) {
    std::vector<float> codes = test::random_vector(K * D, uint32_t(K + D));
    for (auto& v : codes) v = std::round(v * 40);
    const int64_t N = 2 * std::size(gaps) + 3;  // and three rows that are no code
    std::vector<float> x = test::random_vector(N * D, uint32_t(K * D));
    for (auto& v : x) v = std::round(v * 40);
    std::vector<float> want(N);
    std::vector<bool> used(K, false);  // each code in at most one pair, so every pair stays a tie
    for (int64_t i = 0, lo = 3; i < N - 3; ++i, lo += 2) {
      const int64_t gap = gaps[i / 2];
      while (used[lo] || used[lo + gap]) ++lo;
      const int64_t hi = lo + gap;
      used[lo] = used[hi] = true;
      // even rows: the code at lo repeats at hi; odd rows: the code at hi is copied down to lo
      const int64_t src = i % 2 ? hi : lo, dst = i % 2 ? lo : hi;
      std::copy_n(codes.begin() + src * D, D, codes.begin() + dst * D);
      std::copy_n(codes.begin() + lo * D, D, x.begin() + i * D);
    }
    // The exact lowest argmin.
    for (int64_t i = 0; i < N; ++i) {
      double best = INFINITY;
      for (int64_t k = 0; k < K; ++k) {
        double d = 0;
        for (int64_t e = 0; e < D; ++e) d += std::pow(double(x[i * D + e]) - codes[k * D + e], 2);
        if (d < best) best = d, want[i] = float(k);
      }
    }
    Context gpu = Context::vulkan();
    VqCodebook cb = pack_codebook(gpu, codes.data(), K, D);
    Tensor tx = gpu.from({N, D}, x);
    Guarded idx(gpu, {N}), quant(gpu, {N, D});
    vq_search(gpu, tx, cb, idx.tensor(), &quant.tensor());
    EXPECT_EQ(idx.read(), want) << "vq K " << K << " D " << D;
    std::vector<float> rows(N * D);
    for (int64_t i = 0; i < N; ++i)
      std::copy_n(codes.begin() + int64_t(want[i]) * D, D, rows.begin() + i * D);
    EXPECT_EQ(quant.read(), rows) << "vq K " << K << " D " << D;
  }
}

// GEMV (few rows, B stored [N,K]: K split across lanes) and both GEMM variants with N and K
// either side of 64 and 128.
TEST(Subgroup, GemmAndGemvAroundLaneCounts) {
  Context gpu = Context::vulkan();
  uint32_t seed = 300;
  for (int64_t M : {1, 2, 5, 8, 17})
    for (int64_t N : {63, 65, 128})
      for (int64_t K : {64, 124, 129, 132})
        for (const test::NamedVariants& v : test::variant_matrix()) {
          const GemmArgs g{.M = M, .N = N, .K = K, .trans_b = true, .beta = 0.5f};
          const auto a = test::random_vector(M * K, seed++), b = test::random_vector(N * K, seed++);
          const auto bias = test::random_vector(N, seed++), c0 = test::random_vector(M * N, seed++);
          std::vector<float> want = c0;
          gemm_cpu(a.data(), b.data(), bias.data(), want.data(), g);
          Tensor ta = gpu.from({M, K}, a), tb = gpu.from({N, K}, b), tbias = gpu.from({N}, bias);
          Guarded c(gpu, {M, N}, c0);
          gemm(gpu, ta, tb, tbias, c.tensor(), g, v.variants);
          test::expect_close(c.read(), want, 1e-4, shape_name("gemm tb", {M, N, K}) + " " + v.name);
        }
}

// Output lengths around the lane counts (a lane owns steps t0 + l + SG*j; the tile width picks
// from Tout against SG and 2 SG), and weight rows R = Cin*K around them (shuffled SG at a time).
TEST(Subgroup, Conv1dAroundLaneCounts) {
  Context gpu = Context::vulkan(), cpu = Context::cpu();
  uint32_t seed = 400;
  struct Shape {
    int64_t Cin, Cout, K, T;
  };
  for (const Shape s : {Shape{1, 3, 1, 1}, Shape{2, 5, 3, 65}, Shape{7, 9, 9, 127},
                        Shape{1, 2, 65, 129}, Shape{43, 4, 3, 257}, Shape{16, 8, 8, 63}}) {
    const Conv1dArgs a{.pad_left = s.K / 2, .pad_right = (s.K - 1) / 2};
    const int64_t Tout = conv1d_output_length(s.T, s.K, a);
    const auto x = test::random_vector(2 * s.Cin * s.T, seed++);
    const auto w = test::random_vector(s.Cout * s.Cin * s.K, seed++);
    const auto b = test::random_vector(s.Cout, seed++);
    const auto dy = test::random_vector(2 * s.Cout * Tout, seed++);
    std::vector<float> results[2][2];
    for (int backend = 0; backend < 2; ++backend) {
      Context& ctx = backend ? gpu : cpu;
      Tensor tx = ctx.from({2, s.Cin, s.T}, x), tw = ctx.from({s.Cout, s.Cin, s.K}, w);
      Tensor tb = ctx.from({s.Cout}, b), tdy = ctx.from({2, s.Cout, Tout}, dy);
      Guarded y(ctx, {2, s.Cout, Tout}),
          dw(ctx, {s.Cout, s.Cin, s.K}, std::vector<float>(w.size(), 0.0f));
      conv1d_forward(ctx, tx, tw, tb, y.tensor(), a);
      conv1d_backward(ctx, tdy, tx, tw, nullptr, &dw.tensor(), nullptr, a);
      results[backend][0] = y.read();
      results[backend][1] = dw.read();
    }
    const std::string what = shape_name("conv1d", {s.Cin, s.Cout, s.K, s.T});
    test::expect_close(results[1][0], results[0][0], 1e-4, what);
    test::expect_close(results[1][1], results[0][1], 1e-4, what + " dw");
  }
}

// Head dims and key counts around the lane counts (lanes own dims lane + SG*c; keys come in
// blocks of SG).
TEST(Subgroup, AttentionAroundLaneCounts) {
  Context gpu = Context::vulkan(), cpu = Context::cpu();
  uint32_t seed = 500;
  for (int64_t dim : {1, 33, 65, 129})
    for (int64_t Tk : {1, 63, 129})
      for (bool causal : {false, true}) {
        const int64_t Tq = causal ? Tk : 5, heads = 2, E = heads * dim;
        const auto q = test::random_vector(Tq * E, seed++, -2, 2);
        const auto k = test::random_vector(Tk * E, seed++, -2, 2);
        const auto v = test::random_vector(Tk * E, seed++);
        std::vector<float> out[2];
        for (int backend = 0; backend < 2; ++backend) {
          Context& ctx = backend ? gpu : cpu;
          Tensor tq = ctx.from({1, Tq, E}, q), tk = ctx.from({1, Tk, E}, k),
                 tv = ctx.from({1, Tk, E}, v);
          Guarded o(ctx, {1, Tq, E});
          attention(ctx, tq, tk, tv, heads, Tensor(), causal, o.tensor());
          out[backend] = o.read();
        }
        test::expect_close(out[1], out[0], 1e-4,
                           shape_name("attention", {dim, Tq, Tk}) + (causal ? " causal" : ""));
      }
}

}  // namespace
}  // namespace casg
