#include "io/weights.hpp"

#include <algorithm>
#include <bit>
#include <cstring>

#include "core/error.hpp"
#include "core/finite.hpp"
#include "io/safetensors.hpp"
#include "io/torch_checkpoint.hpp"

namespace casg::io {

size_t dtype_size(DType t) {
  switch (t) {
    case DType::F64:
    case DType::I64:
    case DType::U64:
      return 8;
    case DType::F32:
    case DType::I32:
    case DType::U32:
      return 4;
    case DType::F16:
    case DType::BF16:
    case DType::I16:
    case DType::U16:
      return 2;
    default:
      return 1;
  }
}

const char* dtype_name(DType t) {
  static const char* names[] = {"F64", "F32", "F16", "BF16", "I64",  "I32",     "I16",    "I8",
                                "U64", "U32", "U16", "U8",   "BOOL", "F8_E4M3", "F8_E5M2"};
  return names[int(t)];
}

int64_t TensorView::numel() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

bool TensorView::contiguous() const { return strides == contiguous_strides(shape) || numel() <= 1; }

std::vector<int64_t> contiguous_strides(const std::vector<int64_t>& shape) {
  std::vector<int64_t> s(shape.size(), 1);
  for (size_t i = shape.size(); i-- > 1;) s[i - 1] = s[i] * shape[i];
  return s;
}

std::string shape_string(const std::vector<int64_t>& shape) {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

WeightFile::WeightFile(const std::filesystem::path& path)
    : file_(std::make_shared<MappedFile>(path)) {
  const uint8_t* d = file_->data();
  if (file_->size() >= 4 && std::memcmp(d, "PK\x03\x04", 4) == 0) {
    tensors_ = parse_torch_checkpoint(*file_);
  } else if (file_->size() >= 4 && d[0] == 0x80 && d[2] == 0x8a && d[3] == 0x0a) {
    // Pre-1.6 torch.save: a bare pickle stream opening with PROTO and a LONG1 magic number.
    fail(path.string() +
         ": legacy (pre-1.6, non-zip) PyTorch checkpoint; re-save it with "
         "torch.save(obj, path) from PyTorch >= 1.6");
  } else {
    tensors_ = parse_safetensors(*file_);
  }
}

std::unique_ptr<WeightFile> open_weight_file(const std::filesystem::path& path) {
  try {
    return std::make_unique<WeightFile>(path);
  } catch (const Error& e) {
    const std::string msg = e.what();
    fail(msg.find(path.string()) != std::string::npos ? msg : path.string() + ": " + msg);
  }
}

std::vector<std::string> WeightFile::names() const {
  std::vector<std::string> out;
  for (const auto& [name, t] : tensors_) out.push_back(name);
  return out;
}

const TensorView& WeightFile::get(const std::string& name) const {
  const auto it = tensors_.find(name);
  if (it == tensors_.end()) fail(path() + ": no tensor '" + name + "'");
  return it->second;
}

void WeightFile::require(const std::vector<std::string>& names) const {
  std::string missing;
  size_t count = 0;
  for (const auto& n : names)
    if (!has(n)) missing += (count++ ? ", " : "") + n;
  if (count)
    fail(path() + ": " + std::to_string(count) + " tensor" + (count > 1 ? "s" : "") +
         " missing: " + missing);
}

std::vector<uint8_t> WeightFile::get_bytes(const std::string& name) const {
  const TensorView& t = get(name);
  const size_t es = dtype_size(t.dtype), n = size_t(t.numel());
  std::vector<uint8_t> out(n * es);
  if (t.contiguous()) {
    if (n) std::memcpy(out.data(), t.data, out.size());
    return out;
  }
  // Walk the index space in C order; offsets follow the view's strides.
  const size_t rank = t.shape.size();
  std::vector<int64_t> idx(rank, 0);
  for (size_t i = 0; i < n; ++i) {
    int64_t off = 0;
    for (size_t d = 0; d < rank; ++d) off += idx[d] * t.strides[d];
    std::memcpy(out.data() + i * es, t.data + off * int64_t(es), es);
    for (size_t d = rank; d-- > 0;) {
      if (++idx[d] < t.shape[d]) break;
      idx[d] = 0;
    }
  }
  return out;
}

static float half_to_float(uint16_t h) {
  const uint32_t sign = uint32_t(h & 0x8000) << 16;
  uint32_t exp = (h >> 10) & 0x1f, mant = h & 0x3ff;
  uint32_t bits;
  if (exp == 0x1f) {
    bits = sign | 0x7f800000u | (mant << 13);  // inf / nan
  } else if (exp == 0) {
    if (mant == 0) {
      bits = sign;
    } else {  // subnormal: renormalise
      int e = -1;
      do {
        ++e;
        mant <<= 1;
      } while (!(mant & 0x400));
      bits = sign | uint32_t(127 - 15 - e) << 23 | (mant & 0x3ff) << 13;
    }
  } else {
    bits = sign | (exp + 127 - 15) << 23 | mant << 13;
  }
  return std::bit_cast<float>(bits);
}

template <typename T>
static T load(const uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

std::vector<float> WeightFile::get_f32(const std::string& name,
                                       const std::vector<int64_t>& expected_shape) const {
  const TensorView& t = get(name);
  if (!expected_shape.empty() && t.shape != expected_shape)
    fail(path() + ": tensor '" + name + "' has shape " + shape_string(t.shape) + ", expected " +
         shape_string(expected_shape));
  const std::vector<uint8_t> raw = get_bytes(name);
  const size_t n = size_t(t.numel()), es = dtype_size(t.dtype);
  std::vector<float> out(n);
  const uint8_t* p = raw.data();
  for (size_t i = 0; i < n; ++i, p += es) {
    switch (t.dtype) {
      case DType::F32:
        out[i] = load<float>(p);
        break;
      case DType::F64:
        out[i] = float(load<double>(p));
        break;
      case DType::F16:
        out[i] = half_to_float(load<uint16_t>(p));
        break;
      case DType::BF16:
        out[i] = std::bit_cast<float>(uint32_t(load<uint16_t>(p)) << 16);
        break;
      default:
        // Weights are floating point: an integer dtype here is a damaged or relabelled file,
        // whose bytes read as integers would be garbage weights loaded without a word.
        fail(path() + ": tensor '" + name + "' is " + dtype_name(t.dtype) +
             ", not a floating-point tensor");
    }
  }
  // Once, here where every float weight is converted: one NaN weight (or an F64 value beyond
  // float's range) would otherwise run through every layer into frames of NaN.
  check_finite(out, path() + ": tensor '" + name + "'");
  return out;
}

std::vector<int64_t> WeightFile::get_i64(const std::string& name) const {
  const TensorView& t = get(name);
  const std::vector<uint8_t> raw = get_bytes(name);
  const size_t n = size_t(t.numel()), es = dtype_size(t.dtype);
  std::vector<int64_t> out(n);
  const uint8_t* p = raw.data();
  for (size_t i = 0; i < n; ++i, p += es) {
    switch (t.dtype) {
      case DType::I64:
        out[i] = load<int64_t>(p);
        break;
      case DType::I32:
        out[i] = load<int32_t>(p);
        break;
      case DType::I16:
        out[i] = load<int16_t>(p);
        break;
      case DType::I8:
        out[i] = load<int8_t>(p);
        break;
      case DType::U32:
        out[i] = load<uint32_t>(p);
        break;
      case DType::U16:
        out[i] = load<uint16_t>(p);
        break;
      case DType::U8:
      case DType::Bool:
        out[i] = *p;
        break;
      default:
        fail(path() + ": tensor '" + name + "' is " + dtype_name(t.dtype) + ", not an integer");
    }
  }
  return out;
}

}  // namespace casg::io
