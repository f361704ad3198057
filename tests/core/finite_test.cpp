#include "core/finite.hpp"

#include <gtest/gtest.h>

#include <array>
#include <limits>
#include <span>
#include <vector>

#include "tests/error_of.hpp"

namespace casg {
namespace {

using test::error_of;
constexpr float kNan = std::numeric_limits<float>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

TEST(Finite, FindsTheFirstNonFiniteValue) {
  EXPECT_EQ(first_non_finite(std::vector<float>{1, 2, kNan, kNan}), 2u);
  EXPECT_EQ(first_non_finite(std::array<double, 3>{0, -kInf, 1}), 1u);
  EXPECT_EQ(first_non_finite(std::vector<float>{}), 0u);
  // The largest finite values are finite: the check is about NaN and inf only.
  const std::vector<double> big{std::numeric_limits<double>::max(), -1e308};
  EXPECT_EQ(first_non_finite(big), big.size());
}

TEST(Finite, NamesTheElementAndWhatItIs) {
  EXPECT_EQ(error_of([] {
              check_finite(std::vector<float>{0, kNan}, "w.safetensors: 'b'");
            }),
            "w.safetensors: 'b': element 1 is nan");
  const std::vector<double> v{1, 2, kInf};
  EXPECT_EQ(error_of([&] { check_finite(std::span<const double>(v), "x"); }),
            "x: element 2 is inf");
  EXPECT_EQ(error_of([] { check_finite(std::vector<double>{-kInf}, "x"); }),
            "x: element 0 is -inf");
  EXPECT_EQ(error_of([] { check_finite(std::vector<float>{1, 2}, "x"); }), "(no error)");
}

TEST(Finite, NamesRowAndColumnOfARowMajorTable) {
  // Rows of width 7 (a prime: row and column are not interchangeable), value 4 of row 2 bad.
  std::vector<float> v(5 * 7, 0.5f);
  v[2 * 7 + 4] = kNan;
  v[3 * 7] = float(kInf);  // a later one is not the one reported
  EXPECT_EQ(error_of([&] { check_finite_rows(v, 7, "out.bvh"); }),
            "out.bvh: frame 2, channel 4 is nan");
  EXPECT_EQ(error_of([&] { check_finite_rows(v, 7, "mel", "row", "band"); }),
            "mel: row 2, band 4 is nan");
  // Width 1: every element its own row.
  EXPECT_EQ(error_of([] {
              check_finite_rows(std::vector<float>{0, 0, kNan}, 1, "x");
            }),
            "x: frame 2, channel 0 is nan");
  EXPECT_EQ(error_of([] { check_finite_rows(std::vector<float>{0, 1}, 2, "x"); }), "(no error)");
}

}  // namespace
}  // namespace casg
