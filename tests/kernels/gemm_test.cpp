#include "kernels/gemm.hpp"

#include "kernels/linear.hpp"
#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

using test::Guarded;

struct GemmCase {
  int64_t M, N, K;
  bool trans_a, trans_b;
  Activation act;
  float beta;
};

void run_gemm_case(const GemmCase& c, uint32_t seed) {
  Context gpu = Context::vulkan();
  const GemmArgs g{.M = c.M,
                   .N = c.N,
                   .K = c.K,
                   .trans_a = c.trans_a,
                   .trans_b = c.trans_b,
                   .beta = c.beta,
                   .act = c.act};
  auto a = test::random_vector(c.M * c.K, seed);
  auto b = test::random_vector(c.K * c.N, seed + 1);
  auto bias = test::random_vector(c.N, seed + 2);
  auto c0 = test::random_vector(c.M * c.N, seed + 3);
  std::vector<float> want = c0;
  gemm_cpu(a.data(), b.data(), bias.data(), want.data(), g);

  Tensor ta = gpu.from({c.M * c.K}, a), tb = gpu.from({c.K * c.N}, b), tbias = gpu.from({c.N}, bias);
  Guarded out(gpu, {c.M, c.N}, c0);
  gemm(gpu, ta, tb, tbias, out.tensor(), g);
  test::expect_close(out.read(), want, 1e-4,
                     "gemm " + std::to_string(c.M) + "x" + std::to_string(c.N) + "x" +
                         std::to_string(c.K) + (c.trans_a ? " ta" : "") + (c.trans_b ? " tb" : ""));
}

TEST(Gemm, MatchesReferenceOverShapes) {
  const int64_t sizes[][3] = {{1, 1, 1},   {1, 7, 3},    {3, 1, 5},    {8, 32, 8},  {9, 33, 17},
                              {13, 97, 31}, {64, 64, 64}, {2, 3072, 1024}, {127, 65, 129},
                              {256, 300, 200}};
  uint32_t seed = 1;
  for (auto& s : sizes)
    for (int variant = 0; variant < 3; ++variant)
      run_gemm_case({s[0], s[1], s[2], variant == 1, variant == 2, Activation::none, 0.0f},
                    seed++);
}

TEST(Gemm, FusedEpilogue) {
  const Activation acts[] = {Activation::relu, Activation::elu, Activation::gelu,
                             Activation::quick_gelu, Activation::sigmoid, Activation::tanh,
                             Activation::leaky_relu};
  uint32_t seed = 100;
  for (Activation act : acts) run_gemm_case({19, 45, 23, false, false, act, 0.5f}, seed++);
}

TEST(Gemm, LargeCase) { run_gemm_case({300, 517, 260, false, false, Activation::none, 0.0f}, 7); }

// llvmpipe ends a shader's loops after 65535 iterations in all; gemm slices long products.
TEST(Gemm, LongReductionsAreSliced) {
  run_gemm_case({3, 8, 70001, false, false, Activation::tanh, 0.5f}, 40);
  run_gemm_case({9, 5, 40000, true, false, Activation::none, 0.0f}, 41);
  run_gemm_case({9, 8, 40000, true, false, Activation::none, 0.5f}, 42);  // vec4 columns
}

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
}

TEST(Linear, ForwardAndBackwardMatchCpu) {
  for (auto [M, in, out] : {std::tuple{1, 5, 3}, std::tuple{17, 33, 65}, std::tuple{40, 64, 8}}) {
    auto w = test::random_vector(out * in, 11), b = test::random_vector(out, 12);
    auto x = test::random_vector(M * in, 13), dy = test::random_vector(M * out, 14);
    std::vector<std::vector<float>> results[2];
    for (int backend = 0; backend < 2; ++backend) {
      Context ctx = backend ? Context::vulkan() : Context::cpu();
      LinearWeights lw = pack_linear(ctx, w.data(), b.data(), out, in);
      Tensor tx = ctx.from({M, in}, x), tdy = ctx.from({M, out}, dy);
      Tensor y = ctx.zeros({M, out}), dx = ctx.zeros({M, in});
      Tensor dw = ctx.zeros({in, out}), db = ctx.zeros({out});
      linear_forward(ctx, tx, lw, y, Activation::elu);
      linear_backward(ctx, tdy, tx, lw, &dx, &dw, &db);
      results[backend] = {ctx.read(y), ctx.read(dx), ctx.read(dw), ctx.read(db)};
    }
    for (int i = 0; i < 4; ++i) test::expect_close(results[1][i], results[0][i], 1e-4, "linear");
  }
}

}  // namespace
}  // namespace casg
