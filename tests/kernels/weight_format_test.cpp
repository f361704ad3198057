// The packed weight formats (kernels/weight_format.hpp) on the host: rounding, error bounds,
// padding, the stored form. The products that read them are tests/kernels/gemv_packed_test.cpp.
#include "kernels/weight_format.hpp"

#include <cmath>
#include <string>

#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

// Every shape, both formats: each dequantised weight within its format's bound of the original
// (f16: half an ulp of a half, 2^-11 relative, or 2^-25 absolute among the subnormals; q8: half a
// step of its block), finite, and dequantize_row writes exactly `cols` values.
TEST(WeightFormat, RandomShapesStayWithinTheFormatsBound) {
  constexpr int64_t kGuard = 16;
  constexpr float kSentinel = -7.77e7f;
  uint32_t seed = 40;
  for (WeightFormat f : {WeightFormat::f16, WeightFormat::q8})
    for (int64_t rows : {1, 3, 7})
      for (int64_t cols : {1, 2, 31, 33, 97, 128}) {
        SCOPED_TRACE(std::string(weight_format_name(f)) + " " + std::to_string(rows) + "x" +
                     std::to_string(cols));
        const auto w = test::quantizable_weights(rows, cols, seed++);
        const QuantizedMatrix q = quantize(w.data(), rows, cols, f);
        const auto back = dequantize(q);
        ASSERT_EQ(back.size(), w.size());
        EXPECT_FALSE(test::has_nan(back));
        const int64_t blocks = padded_cols(cols) / kQ8Block;
        for (int64_t i = 0; i < rows * cols; ++i) {
          const int64_t r = i / cols, c = i % cols;
          const float bound =
              f == WeightFormat::f16
                  ? std::max(std::fabs(w[i]) * std::ldexp(1.0f, -11), std::ldexp(1.0f, -25))
                  : 0.5f * q.scales[size_t(r * blocks + c / kQ8Block)] * (1 + 1e-5f);
          ASSERT_LE(std::fabs(back[i] - w[i]), bound) << "weight " << c << " of row " << r;
        }
        const int64_t wpr = words_per_row(f, cols);
        for (int64_t r = 0; r < rows; ++r) {
          std::vector<float> out(size_t(cols + 2 * kGuard), kSentinel);
          dequantize_row(f, cols, q.words.data() + r * wpr,
                         q.scales.empty() ? nullptr : q.scales.data() + r * blocks,
                         out.data() + kGuard);
          for (int64_t g = 0; g < kGuard; ++g) {
            ASSERT_EQ(out[size_t(g)], kSentinel) << "write before row " << r;
            ASSERT_EQ(out[size_t(kGuard + cols + g)], kSentinel) << "write past row " << r;
          }
          for (int64_t c = 0; c < cols; ++c)
            ASSERT_EQ(out[size_t(kGuard + c)], back[size_t(r * cols + c)]) << r << "," << c;
        }
      }
}

TEST(WeightFormat, NamesRoundTripAndBadOnesNameTheSource) {
  for (WeightFormat f : {WeightFormat::f32, WeightFormat::f16, WeightFormat::q8})
    EXPECT_EQ(parse_weight_format(weight_format_name(f), "x"), f);
  EXPECT_EQ(test::error_message([] { parse_weight_format("q4", "--weights"); }),
            "--weights: weight format 'q4': expected f32, f16 or q8");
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
  const auto w = test::quantizable_weights(rows, cols, 11);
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
  const auto w = test::quantizable_weights(3, 36, 5);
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
  const auto w = test::quantizable_weights(3, 30, 9);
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
      const auto w = test::quantizable_weights(3, cols, uint32_t(cols));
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
  EXPECT_EQ(test::error_message([&] {
              from_stored(WeightFormat::f16, 1, 2, halves.data(), nullptr, "m: tensor 'w'");
            }),
            "m: tensor 'w': weight 1 of row 0 is not finite");
  const std::vector<uint8_t> q(2, 1);
  const float negative = -0.5f, nan = std::nanf("");
  for (const float* scale : {&negative, &nan})
    EXPECT_EQ(test::error_message(
                  [&] { from_stored(WeightFormat::q8, 1, 2, q.data(), scale, "m: tensor 'w'"); }),
              "m: tensor 'w': scale 0 of row 0 is negative or not finite");
}

}  // namespace
}  // namespace casg
