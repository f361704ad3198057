#pragma once
// NumPy .npy: float32 arrays in C order written (format 1.0), what the CLI writes and tests
// read; read: little-endian float32/float64 and 32/64-bit integers, in C order, as floats.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace casg::io {

struct NpyArray {
  std::vector<int64_t> shape;
  std::vector<float> data;
};

// Fails naming the path, row and column of the first NaN or infinite value (nothing written).
void write_npy(const std::filesystem::path& path, const std::vector<int64_t>& shape,
               const float* data);
// A .npy file's bytes (format 1.0): `shape`, elements of dtype `descr` ('<f4', '<f8', '<i4',
// '<U9', ...) taken from `data`, which must hold exactly that many.
std::string npy_bytes(const std::vector<int64_t>& shape, const std::string& descr,
                      size_t item_bytes, std::string_view data);
// '<f4', '<f8', '<i4', '<i8', '<u4' or '<u8' (converted to float), C order.
NpyArray read_npy(const std::filesystem::path& path);
// The same from the file's bytes (a member of an .npz); errors name `name`.
NpyArray parse_npy(std::string_view bytes, const std::string& name);

// A header's dtype ('f', 'i' or 'u' of `item` bytes), shape and where its data starts, checked
// against the bytes present.
struct NpyHeader {
  char kind = 'f';
  size_t item = 4, data_offset = 0, count = 0;
  std::vector<int64_t> shape;
};
NpyHeader parse_npy_header(std::string_view bytes, const std::string& name);

class MappedFile;
// A float32 .npy read in place from a read-only memory map (io/mmap_file.hpp): nothing is read
// until touched, and release() gives the touched pages back. Fails naming the file unless it is
// float32 in C order.
class MappedNpy {
 public:
  explicit MappedNpy(const std::filesystem::path& path);
  ~MappedNpy();
  const std::vector<int64_t>& shape() const { return shape_; }
  const float* data() const { return data_; }
  size_t size() const { return count_; }
  void release() const;

 private:
  std::unique_ptr<MappedFile> file_;
  std::vector<int64_t> shape_;
  const float* data_ = nullptr;
  size_t count_ = 0;
};

}  // namespace casg::io
