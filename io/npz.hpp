#pragma once
// NumPy .npz archives (np.savez and np.savez_compressed: a zip of one .npy per array, stored or
// deflated), through libzip. Members are read on demand, so an archive may hold arrays of
// dtypes io/npy does not read (strings, objects) as long as nobody asks for them; written
// archives store their members (np.savez's form), whole or not at all (io/atomic_file.hpp).
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "io/npy.hpp"

namespace casg::io {

class NpzFile {
 public:
  // Fails naming the file when it cannot be opened as a zip archive.
  explicit NpzFile(const std::filesystem::path& path);
  ~NpzFile();
  NpzFile(const NpzFile&) = delete;
  NpzFile& operator=(const NpzFile&) = delete;

  const std::filesystem::path& path() const { return path_; }
  std::vector<std::string> names() const;  // the arrays, without ".npy"
  bool has(const std::string& name) const;
  // Fails naming the file and the array when it is absent, damaged or of an unread dtype.
  NpyArray array(const std::string& name) const;

 private:
  struct Archive;
  std::filesystem::path path_;
  std::unique_ptr<Archive> zip_;
};

// One member: its array name (without ".npy") and its .npy bytes (io::npy_bytes).
struct NpzMember {
  std::string name, npy;
};
// A float member with a NaN or infinite value fails naming the path, array, row and column.
void write_npz(const std::filesystem::path& path, const std::vector<NpzMember>& members);

}  // namespace casg::io
