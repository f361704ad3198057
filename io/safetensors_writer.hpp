#pragma once
// Writing safetensors files (read back by io::WeightFile): u64 little-endian header length, the
// JSON header (nlohmann, names in insertion order, padded with spaces so the data starts 8-byte
// aligned, as the spec suggests), then each tensor's C-order little-endian bytes. The file is
// written through io::AtomicFile: it appears whole or not at all.
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "io/weights.hpp"

namespace casg::io {

class SafetensorsWriter {
 public:
  // Adds one F32 tensor (copied); a duplicate name or a size that does not match the shape throws.
  void add(const std::string& name, const std::vector<int64_t>& shape,
           const std::vector<float>& data);
  void add(const std::string& name, const std::vector<int64_t>& shape, const float* data);
  // Adds a tensor of any dtype from its raw bytes (numel(shape) * dtype_size(dtype) of them).
  void add_bytes(const std::string& name, DType dtype, const std::vector<int64_t>& shape,
                 std::vector<uint8_t> bytes);
  // String key/value pairs stored under "__metadata__".
  void metadata(const std::string& key, const std::string& value) { meta_[key] = value; }
  size_t size() const { return tensors_.size(); }
  void write(const std::filesystem::path& path) const;

 private:
  struct Entry {
    std::string name;
    DType dtype;
    std::vector<int64_t> shape;
    std::vector<uint8_t> bytes;
  };
  std::vector<Entry> tensors_;
  std::map<std::string, std::string> meta_;
};

}  // namespace casg::io
