#include "kernels/vq.hpp"

#include <cmath>

#include "kernels/tuner.hpp"
#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

using test::Guarded;

// Exact squared distances in double.
double dist2(const float* a, const float* b, int64_t D) {
  double s = 0;
  for (int64_t d = 0; d < D; ++d) s += (double(a[d]) - b[d]) * (double(a[d]) - b[d]);
  return s;
}

// Checks indices against a plain argmin of exact distances: equal, or (with floating-point data,
// where ‖c‖² − 2x·c rounds differently than the exact distance) a near-tie within tol·scale.
// With tol = 0 the index must be exactly the lowest argmin. quantized must be the chosen rows.
void check_result(const std::vector<float>& x, const std::vector<float>& codes, int64_t N,
                  int64_t K, int64_t D, const std::vector<float>& idx,
                  const std::vector<float>& quant, double tol, const std::string& what) {
  ASSERT_EQ(idx.size(), size_t(N)) << what;
  int mismatches = 0;
  for (int64_t i = 0; i < N; ++i) {
    int64_t best = 0;
    double bd = dist2(&x[i * D], &codes[0], D);
    for (int64_t k = 1; k < K; ++k) {
      const double d = dist2(&x[i * D], &codes[k * D], D);
      if (d < bd) bd = d, best = k;
    }
    const float fi = idx[i];
    ASSERT_TRUE(fi >= 0 && fi < K && fi == std::floor(fi))
        << what << ": index " << fi << " at " << i;
    const int64_t got = static_cast<int64_t>(fi);
    if (got != best) {
      double xn = 0;
      for (int64_t d = 0; d < D; ++d) xn += double(x[i * D + d]) * x[i * D + d];
      const double gd = dist2(&x[i * D], &codes[got * D], D);
      EXPECT_LE(gd - bd, tol * (xn + 1.0))
          << what << ": row " << i << " got " << got << " want " << best;
      ++mismatches;
    }
    if (!quant.empty())
      for (int64_t d = 0; d < D; ++d)
        ASSERT_EQ(quant[i * D + d], codes[got * D + d]) << what << ": quantized row " << i;
  }
  EXPECT_LE(mismatches, std::max<int64_t>(1, N / 100)) << what << ": too many near-ties";
}

// On the CPU backend and on Vulkan with each of `tiles` (the device's when empty).
void run_case(int64_t N, int64_t K, int64_t D, uint32_t seed, std::vector<TileVariant> tiles = {}) {
  const auto x = test::random_vector(N * D, seed), codes = test::random_vector(K * D, seed + 1);
  if (tiles.empty()) {
    Context vulkan = Context::vulkan();
    tiles.push_back(device_variants(vulkan).vq);
  }
  for (size_t run = 0; run <= tiles.size(); ++run) {
    const bool backend = run > 0;
    Context ctx = backend ? Context::vulkan() : Context::cpu();
    const std::string what = "vq N" + std::to_string(N) + " K" + std::to_string(K) + " D" +
                             std::to_string(D) +
                             (backend ? " vulkan " + tiles[run - 1].name() : " cpu");
    VqCodebook cb = pack_codebook(ctx, codes.data(), K, D);
    Guarded idx(ctx, {N}), quant(ctx, {N, D});
    if (backend)
      vq_search(ctx, ctx.from({N, D}, x), cb, idx.tensor(), &quant.tensor(), tiles[run - 1]);
    else
      vq_search(ctx, ctx.from({N, D}, x), cb, idx.tensor(), &quant.tensor());
    check_result(x, codes, N, K, D, idx.read(), quant.read(), 1e-5, what);
    if (backend) {  // indices only
      Guarded idx2(ctx, {N});
      vq_search(ctx, ctx.from({N, D}, x), cb, idx2.tensor(), nullptr, tiles[run - 1]);
      EXPECT_EQ(idx2.read(), idx.read()) << what << " indices only";
    }
  }
}

TEST(Vq, MatchesArgminOverShapes) {
  const int64_t shapes[][3] = {{1, 1, 1},  {7, 3, 5},    {33, 17, 13}, {100, 257, 31},
                               {9, 31, 9}, {64, 64, 64}, {13, 1, 7},   {301, 512, 256}};
  uint32_t seed = 1;
  for (auto& s : shapes) run_case(s[0], s[1], s[2], seed += 10);
}

// Every tile the tuner may choose (kernels/variants.hpp), and 1 x 1, on shapes that leave partial
// tiles of rows and of codes.
TEST(Vq, EveryTileMatchesTheArgmin) {
  std::vector<TileVariant> tiles = vq_candidates();
  tiles.push_back({1, 1});
  const int64_t shapes[][3] = {{1, 1, 1}, {37, 67, 13}, {130, 300, 40}};
  uint32_t seed = 500;
  for (auto& s : shapes) run_case(s[0], s[1], s[2], seed += 10, tiles);
}

TEST(Vq, LargeCodebook) { run_case(11, 8192, 1024, 99); }

// Small integers make every distance exact, so ties are real: both backends must return the
// lowest index among equal distances. Duplicated codes tie by construction.
TEST(Vq, TiesGoToLowestIndex) {
  const int64_t N = 203, K = 77, D = 6;
  std::vector<float> x = test::random_vector(N * D, 5), codes = test::random_vector(K * D, 6);
  for (auto& v : x) v = std::round(v * 2);
  for (auto& v : codes) v = std::round(v * 2);
  for (int64_t k = 40; k < K; ++k)  // codes 40.. repeat codes 0..
    std::copy(codes.begin() + (k - 40) * D, codes.begin() + (k - 39) * D, codes.begin() + k * D);
  for (int64_t i = 0; i < 10; ++i)  // some rows equal to a duplicated code
    std::copy(codes.begin() + (45 + i) * D, codes.begin() + (46 + i) * D, x.begin() + i * D);
  for (int backend = 0; backend < 2; ++backend) {
    Context ctx = backend ? Context::vulkan() : Context::cpu();
    VqCodebook cb = pack_codebook(ctx, codes.data(), K, D);
    Guarded idx(ctx, {N}), quant(ctx, {N, D});
    vq_search(ctx, ctx.from({N, D}, x), cb, idx.tensor(), &quant.tensor());
    const auto got = idx.read();
    check_result(x, codes, N, K, D, got, quant.read(), 0.0, backend ? "ties vulkan" : "ties cpu");
    for (int64_t i = 0; i < 10; ++i) EXPECT_EQ(got[i], float(5 + i)) << "row " << i;
  }
}

TEST(Vq, RejectsBadShapes) {
  Context ctx = Context::vulkan();
  std::vector<float> codes(4 * 3, 1.0f);
  VqCodebook cb = pack_codebook(ctx, codes.data(), 4, 3);
  Tensor x = ctx.zeros({5, 3}), idx = ctx.zeros({5}), q = ctx.zeros({5, 3});
  EXPECT_THROW(vq_search(ctx, ctx.zeros({5, 4}), cb, idx, &q), Error);
  Tensor bad_idx = ctx.zeros({4});
  EXPECT_THROW(vq_search(ctx, x, cb, bad_idx, &q), Error);
  Tensor bad_q = ctx.zeros({5, 2});
  EXPECT_THROW(vq_search(ctx, x, cb, idx, &bad_q), Error);
  EXPECT_THROW(pack_codebook(ctx, codes.data(), 0, 3), Error);
  EXPECT_THROW(vq_search(ctx, x, VqCodebook{}, idx), Error);
}

}  // namespace
}  // namespace casg
