#pragma once
// Weight files by tensor name: safetensors and PyTorch zip checkpoints (torch.save >= 1.6),
// memory-mapped and read natively (no Python). Every failure is one casg::Error naming the file
// and the tensor.
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "io/mmap_file.hpp"

namespace casg::io {

enum class DType {
  F64,
  F32,
  F16,
  BF16,
  I64,
  I32,
  I16,
  I8,
  U64,
  U32,
  U16,
  U8,
  Bool,
  F8E4M3,
  F8E5M2
};
size_t dtype_size(DType t);
const char* dtype_name(DType t);  // safetensors spelling: "F32", "BF16", ...

// A tensor inside the mapped file. `data` points at element [0, ..., 0]; strides are in
// elements (safetensors tensors are always C-contiguous; torch views may not be).
struct TensorView {
  DType dtype = DType::F32;
  std::vector<int64_t> shape, strides;
  const uint8_t* data = nullptr;

  int64_t numel() const;
  bool contiguous() const;
  size_t nbytes() const { return size_t(numel()) * dtype_size(dtype); }
};

std::string shape_string(const std::vector<int64_t>& shape);  // "[3, 4]"
std::vector<int64_t> contiguous_strides(const std::vector<int64_t>& shape);

using TensorMap = std::map<std::string, TensorView>;

class WeightFile {
 public:
  // Dispatches on content: a zip archive is a PyTorch checkpoint, otherwise safetensors.
  explicit WeightFile(const std::filesystem::path& path);

  const std::string& path() const { return file_->name(); }
  bool has(const std::string& name) const { return tensors_.count(name) != 0; }
  std::vector<std::string> names() const;                // sorted
  const TensorView& get(const std::string& name) const;  // error if missing

  // Converted to float32 from F32/F64/F16/BF16 (an integer tensor fails), contiguous (strided
  // views materialised); a NaN or infinite element fails naming the tensor and the element.
  // A non-empty expected_shape must match exactly.
  std::vector<float> get_f32(const std::string& name,
                             const std::vector<int64_t>& expected_shape = {}) const;
  std::vector<int64_t> get_i64(const std::string& name) const;  // integer tensors only
  // Raw bytes in C order (strided views materialised), no conversion.
  std::vector<uint8_t> get_bytes(const std::string& name) const;

  // One error listing every missing name.
  void require(const std::vector<std::string>& names) const;

 private:
  std::shared_ptr<MappedFile> file_;
  TensorMap tensors_;
};

// A WeightFile whose every failure to load names `path` (the parsers' messages mostly do; the
// others get it in front): what the loaders of a user's model directory report.
std::unique_ptr<WeightFile> open_weight_file(const std::filesystem::path& path);

}  // namespace casg::io
