#include "kernels/gemm.hpp"

#include <string>
#include <tuple>

#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

using test::Guarded;

// A product of the tests below: its shape, transposes, fused activation and beta; offsets,
// strides, alpha and the batch as GemmArgs leaves them unless a test sets them.
GemmArgs gemm_case(int64_t M, int64_t N, int64_t K, bool trans_a, bool trans_b, Activation act,
                   float beta) {
  return {.M = M, .N = N, .K = K, .trans_a = trans_a, .trans_b = trans_b, .beta = beta, .act = act};
}

// One product on the Vulkan device with the given variant against gemm_cpu. C is the whole
// c_offset + (M-1)*ldc + N span: elements outside the product (the offset, the gaps between rows
// when ldc > N) must come back as they were.
void run_gemm_case(const GemmArgs& c, uint32_t seed, const test::NamedVariants& variant) {
  Context gpu = Context::vulkan();
  const int64_t last = c.batch - 1;
  const int64_t c_size = c.c_offset + last * c.c_stride + (c.M - 1) * (c.ldc ? c.ldc : c.N) + c.N;
  auto a = test::random_vector(c.a_offset + last * c.a_stride + c.M * c.K, seed);
  auto b = test::random_vector(c.b_offset + last * c.b_stride + c.K * c.N, seed + 1);
  auto bias = test::random_vector(c.N, seed + 2);
  auto c0 = test::random_vector(c_size, seed + 3);
  std::vector<float> want = c0;
  gemm_cpu(a.data(), b.data(), bias.data(), want.data(), c);

  Tensor ta = gpu.from({int64_t(a.size())}, a), tb = gpu.from({int64_t(b.size())}, b);
  Tensor tbias = gpu.from({c.N}, bias);
  Guarded out(gpu, {c_size}, c0);
  gemm(gpu, ta, tb, tbias, out.tensor(), c, variant.variants);
  test::expect_close(out.read(), want, 1e-4,
                     "gemm " + std::to_string(c.M) + "x" + std::to_string(c.N) + "x" +
                         std::to_string(c.K) + (c.trans_a ? " ta" : "") + (c.trans_b ? " tb" : "") +
                         " batch " + std::to_string(c.batch) + " " + variant.name);
}

// Every product test runs on every family, with storage and texel loads, at tile shapes from
// one row and one column group to the tuner's widest.
class GemmVariants : public testing::TestWithParam<test::NamedVariants> {};

TEST_P(GemmVariants, MatchesReferenceOverShapes) {
  // size 1, primes, and non-multiples of the register tiles (16 rows) and the tiled one (64).
  const int64_t sizes[][3] = {{1, 1, 1},      {1, 7, 3},       {3, 1, 5},     {8, 32, 8},
                              {9, 33, 17},    {13, 97, 31},    {64, 64, 64},  {2, 3072, 1024},
                              {127, 65, 129}, {256, 300, 200}, {65, 129, 16}, {67, 131, 15}};
  uint32_t seed = 1;
  for (auto& s : sizes)
    for (int variant = 0; variant < 3; ++variant)
      run_gemm_case(gemm_case(s[0], s[1], s[2], variant == 1, variant == 2, Activation::none, 0.0f),
                    seed++, GetParam());
}

TEST_P(GemmVariants, FusedEpilogue) {
  const Activation acts[] = {Activation::relu,       Activation::elu,     Activation::gelu,
                             Activation::quick_gelu, Activation::sigmoid, Activation::tanh,
                             Activation::leaky_relu};
  uint32_t seed = 100;
  for (Activation act : acts)
    run_gemm_case(gemm_case(19, 45, 23, false, false, act, 0.5f), seed++, GetParam());
}

// Slices of bigger buffers: element offsets into A, B and C, a row stride of C above N, alpha.
// Offsets that are not multiples of 4 also turn the vec4 and GEMV kernels off.
TEST_P(GemmVariants, OffsetsAndRowStride) {
  uint32_t seed = 200;
  for (int64_t off : {0, 3, 64})
    for (int variant = 0; variant < 3; ++variant)
      for (auto [M, N, K] : {std::tuple{1, 9, 8}, std::tuple{5, 68, 20}, std::tuple{66, 17, 33}}) {
        GemmArgs c = gemm_case(M, N, K, variant == 1, variant == 2, Activation::gelu, 0.25f);
        c.a_offset = off;
        c.b_offset = 2 * off;
        c.c_offset = off + 5;
        c.ldc = N + 7;
        c.alpha = -0.75f;
        run_gemm_case(c, seed++, GetParam());
      }
}

// A batch of products in one dispatch (the grid's z), each at its offset plus z strides, against
// gemm_cpu's products one by one (each of which the naive loop below checks). Strides longer than
// a product leave gaps in C that must come back as they were; strides that are not multiples of 4
// turn the vec4 and GEMV kernels off; a stride of 0 shares an operand (one K for every head).
TEST_P(GemmVariants, BatchedProducts) {
  uint32_t seed = 300;
  for (int64_t batch : {1, 2, 7})
    for (int variant = 0; variant < 3; ++variant)
      for (auto [M, N, K] : {std::tuple{1, 8, 12}, std::tuple{5, 13, 7}, std::tuple{37, 68, 20},
                             std::tuple{70, 33, 64}}) {
        GemmArgs c = gemm_case(M, N, K, variant == 1, variant == 2, Activation::elu, 0.5f);
        c.batch = batch;
        c.a_offset = 4;
        c.a_stride = M * K + (variant == 0 ? 4 : 3);
        c.b_stride = batch == 2 ? 0 : K * N + 8;
        c.c_stride = M * N + 5;
        run_gemm_case(c, seed++, GetParam());
      }
}

TEST_P(GemmVariants, LargeCase) {
  run_gemm_case(gemm_case(300, 517, 260, false, false, Activation::none, 0.0f), 7, GetParam());
}

// llvmpipe ends a shader's loops after 65535 iterations in all; gemm slices long products.
TEST_P(GemmVariants, LongReductionsAreSliced) {
  run_gemm_case(gemm_case(3, 8, 70001, false, false, Activation::tanh, 0.5f), 40, GetParam());
  run_gemm_case(gemm_case(9, 5, 40000, true, false, Activation::none, 0.0f), 41, GetParam());
  run_gemm_case(gemm_case(9, 8, 40000, true, false, Activation::none, 0.5f), 42,
                GetParam());  // vec4 columns
}

INSTANTIATE_TEST_SUITE_P(Gemm, GemmVariants, testing::ValuesIn(test::variant_matrix()),
                         [](const auto& info) { return info.param.id; });

TEST(Gemm, CpuReferenceMatchesNaiveLoop) {
  const int64_t M = 5, N = 7, K = 11;
  auto a = test::random_vector(M * K, 1), b = test::random_vector(K * N, 2);
  auto bias = test::random_vector(N, 3);
  std::vector<float> got(M * N, 0.0f), want(M * N);
  const GemmArgs g{.M = M, .N = N, .K = K, .alpha = 0.5f};
  gemm_cpu(a.data(), b.data(), bias.data(), got.data(), g);
  for (int64_t m = 0; m < M; ++m)
    for (int64_t n = 0; n < N; ++n) {
      double s = 0;
      for (int64_t k = 0; k < K; ++k) s += double(a[m * K + k]) * b[k * N + n];
      want[m * N + n] = float(0.5 * s + bias[n]);
    }
  test::expect_close(got, want, 1e-6, "gemm_cpu vs naive");
}

TEST(Gemm, RejectsTooSmallBuffers) {
  Context gpu = Context::vulkan();
  Tensor a = gpu.zeros({4}), b = gpu.zeros({4}), c = gpu.zeros({4});
  const GemmArgs g{.M = 2, .N = 2, .K = 3};
  EXPECT_THROW(gemm(gpu, a, b, Tensor(), c, g), Error);
  // A batch whose last product would run past C (3 + 2 elements of 4).
  const GemmArgs batched{.M = 1, .N = 2, .K = 2, .batch = 2, .c_stride = 3};
  EXPECT_THROW(gemm(gpu, a, b, Tensor(), c, batched), Error);
  EXPECT_NO_THROW(
      gemm(gpu, a, b, Tensor(), c, GemmArgs{.M = 1, .N = 2, .K = 2, .batch = 2, .c_stride = 2}));
}

}  // namespace
}  // namespace casg
