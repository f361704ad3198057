#pragma once
// safetensors: u64 little-endian header length N, N bytes of JSON
// {name: {dtype, shape, data_offsets: [begin, end]}, "__metadata__": {...}}, then the raw
// little-endian C-order data, offsets relative to its start.
#include "io/weights.hpp"

namespace casg::io {

TensorMap parse_safetensors(const MappedFile& file);

// Small writer for tests and tools (F32/F16/BF16/I64 ... as raw bytes); atomic.
struct SafetensorsEntry {
  std::string name;
  DType dtype;
  std::vector<int64_t> shape;
  std::vector<uint8_t> bytes;
};
void write_safetensors(const std::filesystem::path& path, const std::vector<SafetensorsEntry>& t);

}  // namespace casg::io
