#include "kernels/weight_format.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <utility>
#if defined(__F16C__)
#include <immintrin.h>
#endif

#include "core/error.hpp"

namespace casg {

namespace {
// Each format with its name: the one list that naming and parsing read.
constexpr std::pair<WeightFormat, const char*> kFormatNames[] = {
    {WeightFormat::f32, "f32"}, {WeightFormat::f16, "f16"}, {WeightFormat::q8, "q8"}};
}  // namespace

const char* weight_format_name(WeightFormat f) {
  for (const auto& [format, name] : kFormatNames)
    if (format == f) return name;
  return "?";
}

WeightFormat parse_weight_format(const std::string& name, const std::string& what) {
  for (const auto& [format, format_name] : kFormatNames)
    if (name == format_name) return format;
  fail(what + ": weight format '" + name + "': expected f32, f16 or q8");
}

int64_t words_per_row(WeightFormat f, int64_t cols) {
  check(f != WeightFormat::f32, "words_per_row: f32 is not packed");
  return f == WeightFormat::f16 ? padded_cols(cols) / 2 : padded_cols(cols) / 4;
}

namespace {

uint32_t half_bits(float v) {
  return Eigen::half_impl::raw_half_as_uint16(Eigen::half(v));  // round to nearest even
}

float half_value(uint32_t bits) {
  return static_cast<float>(Eigen::half(Eigen::half_impl::raw_uint16_to_half(uint16_t(bits))));
}

}  // namespace

QuantizedMatrix quantize(const float* w, int64_t rows, int64_t cols, WeightFormat f) {
  check(f != WeightFormat::f32, "quantize: f32 is the unquantised format");
  check(cols >= 1 && rows >= 0, "quantize: a matrix of " + std::to_string(rows) + " x " +
                                    std::to_string(cols) + " weights");
  for (int64_t i = 0; i < rows * cols; ++i)
    check(std::isfinite(w[i]), [&] {
      return "quantize: weight " + std::to_string(i % cols) + " of row " +
             std::to_string(i / cols) + " is not finite";
    });
  QuantizedMatrix q{f, rows, cols, {}, {}};
  const int64_t stride = padded_cols(cols), wpr = words_per_row(f, cols);
  q.words.assign(static_cast<size_t>(rows * wpr), 0u);
  std::vector<float> row(static_cast<size_t>(stride), 0.0f);  // zeros past cols
  if (f == WeightFormat::q8) q.scales.resize(static_cast<size_t>(rows * stride / kQ8Block));
  for (int64_t r = 0; r < rows; ++r) {
    std::copy(w + r * cols, w + (r + 1) * cols, row.begin());
    uint32_t* words = q.words.data() + r * wpr;
    if (f == WeightFormat::f16) {
      for (int64_t c = 0; c < stride; c += 2)
        words[c / 2] = half_bits(row[size_t(c)]) | half_bits(row[size_t(c + 1)]) << 16;
      continue;
    }
    for (int64_t b = 0; b < stride / kQ8Block; ++b) {
      const float* block = row.data() + b * kQ8Block;
      float amax = 0.0f;
      for (int64_t j = 0; j < kQ8Block; ++j) amax = std::max(amax, std::fabs(block[j]));
      const float d = amax / 127.0f, inv = d != 0.0f ? 1.0f / d : 0.0f;
      q.scales[size_t(r * (stride / kQ8Block) + b)] = d;
      for (int64_t j = 0; j < kQ8Block; ++j) {
        const auto v = static_cast<int8_t>(std::clamp(std::lround(block[j] * inv), -127l, 127l));
        const int64_t at = b * kQ8Block + j;
        words[at / 4] |= uint32_t(uint8_t(v)) << (8 * (at % 4));
      }
    }
  }
  return q;
}

QuantizedMatrix pad_columns(const QuantizedMatrix& q, int64_t cols) {
  check(cols >= q.cols, "pad_columns: " + std::to_string(cols) + " columns, fewer than the " +
                            std::to_string(q.cols) + " stored");
  QuantizedMatrix out{q.format, q.rows, cols, {}, {}};
  const int64_t old_words = words_per_row(q.format, q.cols),
                new_words = words_per_row(q.format, cols);
  const int64_t old_scales = padded_cols(q.cols) / kQ8Block,
                new_scales = padded_cols(cols) / kQ8Block;
  out.words.assign(static_cast<size_t>(q.rows * new_words), 0u);
  if (q.format == WeightFormat::q8)
    out.scales.assign(static_cast<size_t>(q.rows * new_scales), 0.0f);
  for (int64_t r = 0; r < q.rows; ++r) {
    std::copy_n(q.words.begin() + r * old_words, old_words, out.words.begin() + r * new_words);
    if (q.format == WeightFormat::q8)
      std::copy_n(q.scales.begin() + r * old_scales, old_scales,
                  out.scales.begin() + r * new_scales);
  }
  return out;
}

// Both loops vectorise: the int8 by the compiler (widen, convert, multiply), the halves by F16C's
// vcvtph2ps where the build targets it (CASG_NATIVE on a CPU that has it), else one at a time.
// Either conversion of a half is exact, so the two give the same floats.
void dequantize_row(WeightFormat f, int64_t cols, const uint32_t* words, const float* scales,
                    float* out) {
  if (f == WeightFormat::f16) {
    int64_t c = 0;
#if defined(__F16C__) && defined(__AVX__)
    for (; c + 8 <= cols; c += 8)
      _mm256_storeu_ps(
          out + c,
          _mm256_cvtph_ps(_mm_loadu_si128(reinterpret_cast<const __m128i*>(words + c / 2))));
#endif
    for (; c < cols; ++c) out[c] = half_value(words[c / 2] >> (16 * (c % 2)));
    return;
  }
  int8_t q[kQ8Block];
  for (int64_t b = 0; b * kQ8Block < cols; ++b) {
    std::memcpy(q, words + b * (kQ8Block / 4), sizeof q);
    const float d = scales[b];
    const int64_t n = std::min(kQ8Block, cols - b * kQ8Block);
    for (int64_t j = 0; j < n; ++j)
      out[b * kQ8Block + j] = static_cast<float>(q[j]) * d;  // the shader's float(q) * d
  }
}

std::vector<float> dequantize(const QuantizedMatrix& q) {
  std::vector<float> out(static_cast<size_t>(q.rows * q.cols));
  const int64_t wpr = words_per_row(q.format, q.cols), spr = padded_cols(q.cols) / kQ8Block;
  for (int64_t r = 0; r < q.rows; ++r)
    dequantize_row(q.format, q.cols, q.words.data() + r * wpr,
                   q.scales.empty() ? nullptr : q.scales.data() + r * spr, out.data() + r * q.cols);
  return out;
}

std::vector<uint8_t> stored_values(const QuantizedMatrix& q) {
  const int64_t wpr = words_per_row(q.format, q.cols);
  const size_t width = q.format == WeightFormat::f16 ? 2 : 1;  // bytes a weight
  std::vector<uint8_t> out(static_cast<size_t>(q.rows * q.cols) * width);
  for (int64_t r = 0; r < q.rows; ++r)  // a row's words hold its weights in order, little-endian
    std::memcpy(out.data() + size_t(r * q.cols) * width, q.words.data() + r * wpr,
                size_t(q.cols) * width);
  return out;
}

QuantizedMatrix from_stored(WeightFormat f, int64_t rows, int64_t cols, const uint8_t* values,
                            const float* scales, const std::string& what) {
  check(f != WeightFormat::f32, "from_stored: f32 is the unquantised format");
  check(cols >= 1 && rows >= 0,
        what + ": a matrix of " + std::to_string(rows) + " x " + std::to_string(cols) + " weights");
  QuantizedMatrix q{f, rows, cols, {}, {}};
  const int64_t wpr = words_per_row(f, cols), blocks = padded_cols(cols) / kQ8Block;
  const size_t width = f == WeightFormat::f16 ? 2 : 1;
  q.words.assign(static_cast<size_t>(rows * wpr), 0u);  // the padding: zero weights
  for (int64_t r = 0; r < rows; ++r)
    std::memcpy(q.words.data() + r * wpr, values + size_t(r * cols) * width, size_t(cols) * width);
  if (f == WeightFormat::f16) {
    for (int64_t i = 0; i < rows * cols; ++i) {
      uint16_t bits;
      std::memcpy(&bits, values + 2 * i, 2);
      check((bits & 0x7c00u) != 0x7c00u, [&] {  // exponent all ones: infinity or NaN
        return what + ": weight " + std::to_string(i % cols) + " of row " +
               std::to_string(i / cols) + " is not finite";
      });
    }
    return q;
  }
  q.scales.assign(scales, scales + rows * blocks);
  for (size_t i = 0; i < q.scales.size(); ++i)
    check(std::isfinite(q.scales[i]) && q.scales[i] >= 0.0f, [&] {
      return what + ": scale " + std::to_string(i % size_t(blocks)) + " of row " +
             std::to_string(i / size_t(blocks)) + " is negative or not finite";
    });
  return q;
}

}  // namespace casg
