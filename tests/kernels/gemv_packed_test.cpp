#include "kernels/gemv_packed.hpp"

#include <cmath>
#include <string>

#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

using test::Guarded;

// Random weights with a few blocks far louder than the rest (per-block scales must follow them)
// and one block of zeros (scale 0).
std::vector<float> weights(int64_t rows, int64_t cols, uint32_t seed) {
  auto w = test::random_vector(static_cast<size_t>(rows * cols), seed);
  for (size_t i = 0; i < w.size(); i += 7 * kQ8Block) w[i] *= 40.0f;
  if (w.size() >= 2 * kQ8Block) std::fill(w.begin() + kQ8Block, w.begin() + 2 * kQ8Block, 0.0f);
  return w;
}

TEST(WeightFormat, NamesRoundTripAndBadOnesNameTheSource) {
  for (WeightFormat f : {WeightFormat::f32, WeightFormat::f16, WeightFormat::q8})
    EXPECT_EQ(parse_weight_format(weight_format_name(f), "x"), f);
  try {
    parse_weight_format("q4", "--weights");
    FAIL() << "q4 was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("--weights: weight format 'q4'"), std::string::npos);
  }
}

TEST(WeightFormat, F16IsRoundToNearestAndExactOnHalves) {
  // 1 + 2^-11 is halfway between two halves: it rounds to the even one (1.0); 1 + 3·2^-11 to
  // 1 + 2^-9. 65504 is the largest half; 2^-24 the smallest subnormal.
  std::vector<float> w(kQ8Block, 0.25f);
  w[0] = 1.0f + std::ldexp(1.0f, -11);
  w[1] = 1.0f + 3 * std::ldexp(1.0f, -11);
  w[2] = 65504.0f;
  w[3] = std::ldexp(1.0f, -24);
  w[4] = -3.5f;
  const auto back = dequantize(quantize(w.data(), 1, kQ8Block, WeightFormat::f16));
  EXPECT_EQ(back[0], 1.0f);
  EXPECT_EQ(back[1], 1.0f + std::ldexp(1.0f, -9));
  EXPECT_EQ(back[2], 65504.0f);
  EXPECT_EQ(back[3], std::ldexp(1.0f, -24));
  EXPECT_EQ(back[4], -3.5f);
  EXPECT_EQ(back[5], 0.25f);
}

TEST(WeightFormat, Q8ErrorIsAtMostHalfAStepOfItsBlock) {
  const int64_t rows = 5, cols = 3 * kQ8Block;
  const auto w = weights(rows, cols, 11);
  const QuantizedMatrix q = quantize(w.data(), rows, cols, WeightFormat::q8);
  ASSERT_EQ(q.scales.size(), size_t(rows * 3));
  const auto back = dequantize(q);
  for (int64_t i = 0; i < rows * cols; ++i) {
    const float d = q.scales[i / kQ8Block];
    ASSERT_LE(std::fabs(back[i] - w[i]), 0.5f * d * (1 + 1e-5f)) << "weight " << i;
  }
  EXPECT_EQ(q.scales[1], 0.0f);  // the zero block
  for (int64_t i = kQ8Block; i < 2 * kQ8Block; ++i) EXPECT_EQ(back[i], 0.0f);
  // The largest weight of a block is stored as ±127 exactly.
  const float amax = std::fabs(w[0]);
  EXPECT_FLOAT_EQ(std::fabs(back[0]), amax);
}

// Rows of 36 weights are stored as 64: a whole block and a block of 4 weights and 28 zeros.
TEST(WeightFormat, RowsArePaddedToWholeBlocks) {
  const auto w = weights(3, 36, 5);
  for (WeightFormat f : {WeightFormat::f16, WeightFormat::q8}) {
    const QuantizedMatrix q = quantize(w.data(), 3, 36, f);
    EXPECT_EQ(words_per_row(f, 36), f == WeightFormat::f16 ? 32 : 16);
    ASSERT_EQ(q.words.size(), size_t(3 * words_per_row(f, 36)));
    EXPECT_EQ(q.scales.size(), f == WeightFormat::q8 ? 6u : 0u);
    const auto back = dequantize(q);
    ASSERT_EQ(back.size(), w.size());
    EXPECT_LE(test::relative_error(back, w), f == WeightFormat::f16 ? 1e-3 : 2e-2);
    // The padding past weight 36 of each row is zero: the last word of row 0 is all zero bits.
    EXPECT_EQ(q.words[size_t(words_per_row(f, 36) - 1)], 0u);
  }
}

// Appending zero columns keeps every stored value: within the padded stride the words are the
// same, past it zero words (and scales) follow each row.
TEST(WeightFormat, PaddingColumnsIsExact) {
  const auto w = weights(3, 30, 9);
  for (WeightFormat f : {WeightFormat::f16, WeightFormat::q8}) {
    const QuantizedMatrix q = quantize(w.data(), 3, 30, f);
    for (int64_t cols : {30, 32, 33, 100}) {
      const QuantizedMatrix p = pad_columns(q, cols);
      const auto a = dequantize(q), b = dequantize(p);
      for (int64_t r = 0; r < 3; ++r)
        for (int64_t c = 0; c < cols; ++c)
          ASSERT_EQ(b[size_t(r * cols + c)], c < 30 ? a[size_t(r * 30 + c)] : 0.0f)
              << r << "," << c;
    }
    EXPECT_THROW(pad_columns(q, 29), Error);
  }
}

TEST(WeightFormat, RejectsEmptyRowsAndNonFiniteWeights) {
  std::vector<float> w(2 * 64, 0.5f);
  EXPECT_THROW(quantize(w.data(), 2, 0, WeightFormat::q8), Error);
  EXPECT_THROW(quantize(w.data(), 1, 64, WeightFormat::f32), Error);
  w[40] = std::nanf("");
  EXPECT_THROW(quantize(w.data(), 1, 64, WeightFormat::f16), Error);
}

// A model file stores the weights unpadded (model/quantize.hpp): halves, or int8 beside the
// scales. Reading them back gives the same words, padding included, so the same values.
TEST(WeightFormat, StoredFormRoundTripsExactly) {
  for (WeightFormat f : {WeightFormat::f16, WeightFormat::q8})
    for (int64_t cols : {1, 31, 32, 45, 100}) {
      const auto w = weights(3, cols, uint32_t(cols));
      const QuantizedMatrix q = quantize(w.data(), 3, cols, f);
      const std::vector<uint8_t> stored = stored_values(q);
      ASSERT_EQ(stored.size(), size_t(3 * cols * (f == WeightFormat::f16 ? 2 : 1)));
      const QuantizedMatrix back =
          from_stored(f, 3, cols, stored.data(), q.scales.empty() ? nullptr : q.scales.data(), "t");
      EXPECT_EQ(back.words, q.words) << weight_format_name(f) << " " << cols;
      EXPECT_EQ(back.scales, q.scales);
    }
}

TEST(WeightFormat, StoredFormRejectsNonFiniteHalvesAndBadScales) {
  const std::vector<uint8_t> halves{0x00, 0x3c, 0x00, 0x7c};  // 1.0, +infinity
  const auto message = [](auto&& f) {
    try {
      f();
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message([&] {
              from_stored(WeightFormat::f16, 1, 2, halves.data(), nullptr, "m: tensor 'w'");
            }),
            "m: tensor 'w': weight 1 of row 0 is not finite");
  const std::vector<uint8_t> q(2, 1);
  const float negative = -0.5f, nan = std::nanf("");
  for (const float* scale : {&negative, &nan})
    EXPECT_EQ(
        message([&] { from_stored(WeightFormat::q8, 1, 2, q.data(), scale, "m: tensor 'w'"); }),
        "m: tensor 'w': scale 0 of row 0 is negative or not finite");
}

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
  const auto w = weights(c.N, c.K, seed);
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
  const auto w = weights(4, 64, 1);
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
