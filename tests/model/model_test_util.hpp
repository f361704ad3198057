#pragma once
// Shared by the model tests: temporary model directories and a copy of a weight file with one
// tensor removed or replaced, to check the one-line file + tensor errors.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "core/error.hpp"
#include "io/safetensors.hpp"
#include "io/safetensors_writer.hpp"
#include "io/weights.hpp"
#include "tests/error_of.hpp"

namespace casg::test {

inline const std::string kModelData = std::string(CASG_TEST_DATA) + "/model/";

// A fresh empty directory under the system temp dir, removed by the destructor.
class TempDir {
 public:
  explicit TempDir(const std::string& name)
      : path_(std::filesystem::temp_directory_path() /
              ("casg_m_" + std::to_string(::getpid()) + "_" + name)) {
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

// dst/config.json (+ preprocessor_config.json when present) and one weight file from src.
inline void copy_model(const std::filesystem::path& src, const std::filesystem::path& dst,
                       const std::string& weight_file) {
  for (const char* f : {"config.json", "preprocessor_config.json"})
    if (std::filesystem::exists(src / f))
      std::filesystem::copy_file(src / f, dst / f,
                                 std::filesystem::copy_options::overwrite_existing);
  std::filesystem::copy_file(src / weight_file, dst / weight_file,
                             std::filesystem::copy_options::overwrite_existing);
}

// Rewrites src's tensors into dst as safetensors, without `drop` and with `reshape` given a
// different shape (its first element repeated or cut), so a loader must name them.
inline void rewrite_weights(const std::filesystem::path& src, const std::filesystem::path& dst,
                            const std::string& drop, const std::string& reshape = "") {
  const io::WeightFile w(src);
  io::SafetensorsWriter out;
  for (const auto& name : w.names()) {
    if (name == drop) continue;
    const io::TensorView& t = w.get(name);
    std::vector<int64_t> shape = t.shape;
    std::vector<uint8_t> bytes = w.get_bytes(name);
    if (name == reshape) {  // one element more along dim 0
      const size_t row = bytes.size() / size_t(shape[0]);
      bytes.insert(bytes.end(), bytes.begin(), bytes.begin() + long(row));
      shape[0] += 1;
    }
    out.add_bytes(name, t.dtype, shape, std::move(bytes));
  }
  out.write(dst);
}

}  // namespace casg::test
