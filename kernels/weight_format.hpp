#pragma once
// Weights in fewer bytes for the products that stream them (the GEMV path: a generation's frame
// loop at batch <= 8 reads every weight once per frame, so its speed is set by the bytes, and on
// llvmpipe by the loads, per weight):
//   f32: as trained;
//   f16: IEEE half, round to nearest even, two per 32-bit word (the lower half first);
//   q8:  int8 in blocks of 32 consecutive weights of a row, each block with one fp32 scale d:
//        weight = d * q, d = max |w| / 127, q = round(w / d) in [-127, 127] (ggml's Q8_0, with
//        an fp32 scale instead of fp16), four per word, little-endian.
// Each row is stored padded with zero weights to whole blocks of 32 (the shader reads a row as
// 16-byte loads of whole blocks).
// Activations and sums stay fp32. Both backends dequantise a value the same way
// (dequantize_row), so they agree on every dequantised weight bit for bit.
#include <cstdint>
#include <string>
#include <vector>

namespace casg {

enum class WeightFormat { f32, f16, q8 };

constexpr int64_t kQ8Block = 32;

// "f32" | "f16" | "q8"; parse_weight_format throws casg::Error naming `what` for anything else.
const char* weight_format_name(WeightFormat f);
WeightFormat parse_weight_format(const std::string& name, const std::string& what);

// A row's stored length: cols padded to whole blocks.
constexpr int64_t padded_cols(int64_t cols) { return (cols + kQ8Block - 1) / kQ8Block * kQ8Block; }

// A [rows, cols] matrix in f16 or q8, on the host: `words` holds the padded rows one after the
// other (words_per_row each); `scales` [rows, padded_cols / 32] for q8, else empty.
struct QuantizedMatrix {
  WeightFormat format = WeightFormat::f16;
  int64_t rows = 0, cols = 0;
  std::vector<uint32_t> words;
  std::vector<float> scales;
};

int64_t words_per_row(WeightFormat f, int64_t cols);

// w: [rows, cols] row-major, finite, cols >= 1. Throws casg::Error otherwise or if f is f32.
QuantizedMatrix quantize(const float* w, int64_t rows, int64_t cols, WeightFormat f);
// The same matrix with zero columns appended up to `cols` (>= q.cols): exact, the stored values
// do not change (a layer whose input is padded to a multiple of 4).
QuantizedMatrix pad_columns(const QuantizedMatrix& q, int64_t cols);
// One row's `cols` dequantised values into out, from its words (and its scales, q8).
void dequantize_row(WeightFormat f, int64_t cols, const uint32_t* words, const float* scales,
                    float* out);
std::vector<float> dequantize(const QuantizedMatrix& q);

// The stored form in a model file (docs/MODEL.md), without the padding: f16 as [rows, cols]
// halves (2 bytes each), q8 as [rows, cols] int8 (1 byte each) whose scales are q.scales,
// [rows, padded_cols / 32]. Little-endian, C order.
std::vector<uint8_t> stored_values(const QuantizedMatrix& q);
// Its inverse (scales: q8 only). `what` names the tensor in the error a non-finite half or
// scale, or a negative scale, raises.
QuantizedMatrix from_stored(WeightFormat f, int64_t rows, int64_t cols, const uint8_t* values,
                            const float* scales, const std::string& what);

}  // namespace casg
