#pragma once
// NumPy .npy (format 1.0) for float32 arrays in C order: what the CLI writes and tests read.
#include <cstdint>
#include <filesystem>
#include <vector>

namespace casg::io {

struct NpyArray {
  std::vector<int64_t> shape;
  std::vector<float> data;
};

void write_npy(const std::filesystem::path& path, const std::vector<int64_t>& shape,
               const float* data);
NpyArray read_npy(const std::filesystem::path& path);  // '<f4' or '<f8' (converted), C order

}  // namespace casg::io
