#pragma once
// Writing float32 weight files in the safetensors format (read back by io::WeightFile):
// u64 little-endian header length, the JSON header (nlohmann, names in insertion order, padded
// with spaces so the data starts 8-byte aligned), then each tensor's C-order data. The file is
// written through io::AtomicFile: it appears whole or not at all.
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace casg::io {

struct F32Tensor {
  std::string name;
  std::vector<int64_t> shape;
  std::vector<float> data;  // numel(shape) values
};

class SafetensorsWriter {
 public:
  // Adds one tensor (copied); a duplicate name or a size that does not match the shape throws.
  void add(const std::string& name, const std::vector<int64_t>& shape, const std::vector<float>& data);
  void add(const std::string& name, const std::vector<int64_t>& shape, const float* data);
  // String key/value pairs stored under "__metadata__".
  void metadata(const std::string& key, const std::string& value) { meta_[key] = value; }
  size_t size() const { return tensors_.size(); }
  void write(const std::filesystem::path& path) const;

 private:
  std::vector<F32Tensor> tensors_;
  std::map<std::string, std::string> meta_;
};

}  // namespace casg::io
