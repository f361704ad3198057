#include "kernels/gemv_packed.hpp"

#include <cmath>
#include <string>

#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

using test::Guarded;

struct PackedCase {
  int64_t M, N, K;
  WeightFormat format;
  Activation act = Activation::none;
  float beta = 0.0f;
  int64_t a_offset = 0, c_offset = 0, ldc = 0;
  bool with_bias = true;
};

std::string describe(const PackedCase& c) {
  return std::string(weight_format_name(c.format)) + " " + std::to_string(c.M) + "x" +
         std::to_string(c.N) + "x" + std::to_string(c.K);
}

// The product on `ctx` against gemm_cpu on the dequantised weights: both see the same weight
// values, so only the summation order differs.
void run_packed_case(Context& ctx, const PackedCase& c, uint32_t seed) {
  const auto w = test::quantizable_weights(c.N, c.K, seed);
  const QuantizedMatrix q = quantize(w.data(), c.N, c.K, c.format);
  const auto dq = dequantize(q);
  const int64_t ldc = c.ldc ? c.ldc : c.N;
  const int64_t c_size = c.c_offset + (c.M - 1) * ldc + c.N;
  const auto a = test::random_vector(c.a_offset + c.M * c.K, seed + 1);
  const auto bias = test::random_vector(c.N, seed + 2);
  const auto c0 = test::random_vector(c_size, seed + 3);
  const GemmArgs g{.M = c.M,
                   .N = c.N,
                   .K = c.K,
                   .beta = c.beta,
                   .act = c.act,
                   .a_offset = c.a_offset,
                   .c_offset = c.c_offset,
                   .ldc = c.ldc};
  std::vector<float> want = c0;
  GemmArgs ref = g;
  ref.trans_b = true;
  gemm_cpu(a.data(), dq.data(), c.with_bias ? bias.data() : nullptr, want.data(), ref);

  const PackedMatrix p = pack_matrix(ctx, q);
  Tensor ta = ctx.from({int64_t(a.size())}, a);
  Tensor tbias = c.with_bias ? ctx.from({c.N}, bias) : Tensor();
  Guarded out(ctx, {c_size}, c0);
  gemv_packed(ctx, ta, p, tbias, out.tensor(), g);
  test::expect_close(out.read(), want, 2e-6 * std::sqrt(double(c.K)), describe(c));
}

class GemvPackedOn : public testing::TestWithParam<Backend> {
 protected:
  Context ctx = GetParam() == Backend::cpu ? Context::cpu() : Context::vulkan();
};

TEST_P(GemvPackedOn, MatchesTheDequantisedProductOverShapes) {
  uint32_t seed = 100;
  // K: under a block, one, part blocks (4, 36, 100, 1260: rows padded), a lane count's worth and
  // not (8 lanes read 64 f16 / 128 q8 weights a step); N: 1, primes, not a multiple of the rows
  // a workgroup takes.
  for (WeightFormat f : {WeightFormat::f16, WeightFormat::q8})
    for (int64_t M : {1, 2, 3, 5, 8, 9, 17})
      for (auto [N, K] : {std::pair<int64_t, int64_t>{1, 4},
                          {3, 32},
                          {7, 36},
                          {13, 100},
                          {11, 160},
                          {67, 512},
                          {5, 1260}})
        run_packed_case(ctx, {M, N, K, f}, seed++);
}

// Beyond 8 rows the kernel runs blocks of 8 (the last one partial): a batch, or a sequence's
// frames at once (the SEM's GRUs, the audio encoder's frame-wise Linear).
TEST_P(GemvPackedOn, ManyRowsRunInBlocksOfEight) {
  uint32_t seed = 300;
  for (WeightFormat f : {WeightFormat::f16, WeightFormat::q8})
    for (int64_t M : {16, 37, 64})
      for (auto [N, K] : {std::pair<int64_t, int64_t>{1, 36}, {29, 128}, {67, 516}})
        run_packed_case(ctx, {M, N, K, f}, seed++);
  run_packed_case(ctx, {41, 23, 96, WeightFormat::q8, Activation::elu, 1.0f, 12, 7, 30}, seed++);
}

TEST_P(GemvPackedOn, FusedEpilogueOffsetsAndRowStride) {
  uint32_t seed = 200;
  for (WeightFormat f : {WeightFormat::f16, WeightFormat::q8}) {
    run_packed_case(ctx, {3, 29, 64, f, Activation::gelu, 1.0f, 8, 5, 40}, seed++);
    run_packed_case(ctx, {1, 31, 128, f, Activation::tanh, 0.5f, 4, 3, 0, false}, seed++);
    run_packed_case(ctx, {8, 96, 1024, f, Activation::sigmoid, 0.0f}, seed++);
  }
}

INSTANTIATE_TEST_SUITE_P(Backends, GemvPackedOn, testing::Values(Backend::cpu, Backend::vulkan),
                         [](const auto& info) {
                           return info.param == Backend::cpu ? std::string("Cpu")
                                                             : std::string("Vulkan");
                         });

TEST(GemvPacked, RejectsWhatItCannotRun) {
  Context ctx = Context::cpu();
  const auto w = test::quantizable_weights(4, 64, 1);
  const PackedMatrix p = pack_matrix(ctx, quantize(w.data(), 4, 64, WeightFormat::q8));
  Tensor a = ctx.zeros({9, 64}), c = ctx.zeros({9, 4});
  EXPECT_THROW(gemv_packed(ctx, a, p, Tensor(), c, {.M = 10, .N = 4, .K = 64}), Error);
  EXPECT_THROW(gemv_packed(ctx, a, p, Tensor(), c, {.M = 1, .N = 4, .K = 32}), Error);
  EXPECT_THROW(gemv_packed(ctx, a, p, Tensor(), c, {.M = 1, .N = 4, .K = 64, .a_offset = 2}),
               Error);
  const PackedMatrix ragged = pack_matrix(ctx, quantize(w.data(), 4, 62, WeightFormat::f16));
  EXPECT_THROW(gemv_packed(ctx, a, ragged, Tensor(), c, {.M = 1, .N = 4, .K = 62}), Error);
  EXPECT_THROW(gemv_packed(ctx, a, p, Tensor(), c, {.M = 1, .N = 4, .K = 64, .trans_b = true}),
               Error);
  EXPECT_THROW(gemv_packed(ctx, a, p, Tensor(), c, {.M = 1, .N = 4, .K = 64, .batch = 2}), Error);
  Tensor small = ctx.zeros({3});
  EXPECT_THROW(gemv_packed(ctx, a, p, Tensor(), small, {.M = 1, .N = 4, .K = 64}), Error);
}

}  // namespace
}  // namespace casg
