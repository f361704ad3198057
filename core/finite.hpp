#pragma once
// The one check that no NaN or infinity leaves casg unannounced: weights when they are loaded,
// every output before it is written. A non-finite value is refused where it is first seen,
// naming where it came from ("walk.bvh: frame 12, channel 3 is nan"), because downstream it only
// ever shows up as a file full of "nan" written with exit 0.
#include <cmath>
#include <concepts>
#include <cstddef>
#include <ranges>
#include <string>

#include "core/error.hpp"

namespace casg {

// Any contiguous run of floats or doubles: a std::vector, a std::span, an array.
template <class R>
concept FloatRange =
    std::ranges::contiguous_range<R> && std::floating_point<std::ranges::range_value_t<R>>;

// "nan", "inf" or "-inf": how a value that failed the check reads in a message.
inline std::string non_finite_name(double v) {
  return std::isnan(v) ? "nan" : (v > 0 ? "inf" : "-inf");
}

// The index of the first NaN or infinity in `values`, or values.size() when every one is finite.
template <FloatRange R>
size_t first_non_finite(const R& values) {
  const size_t n = std::ranges::size(values);
  const auto* v = std::ranges::data(values);
  for (size_t i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return i;
  return n;
}

// Fails with "what: element i is nan" at the first non-finite value.
template <FloatRange R>
void check_finite(const R& values, const std::string& what) {
  const size_t i = first_non_finite(values);
  if (i < std::ranges::size(values))
    fail(what + ": element " + std::to_string(i) + " is " +
         non_finite_name(std::ranges::data(values)[i]));
}

// For row-major rows of `width` values: "what: frame 12, channel 3 is nan" (`row` and `column`
// name the two axes).
template <FloatRange R>
void check_finite_rows(const R& values, size_t width, const std::string& what,
                       const char* row = "frame", const char* column = "channel") {
  const size_t i = first_non_finite(values);
  if (i == std::ranges::size(values)) return;
  const size_t w = width ? width : 1;
  fail(what + ": " + row + " " + std::to_string(i / w) + ", " + column + " " +
       std::to_string(i % w) + " is " + non_finite_name(std::ranges::data(values)[i]));
}

}  // namespace casg
