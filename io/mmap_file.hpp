#pragma once
// A read-only memory map of a whole file. Weight files are mapped rather than read so that a
// multi-GB checkpoint costs page-cache, not heap, and tensors can be viewed in place.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>

namespace casg::io {

class MappedFile {
 public:
  explicit MappedFile(const std::filesystem::path& path);  // throws casg::Error naming the file
  ~MappedFile();
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;

  const uint8_t* data() const { return data_; }
  size_t size() const { return size_; }
  const std::string& name() const { return name_; }
  // Drops the pages this process has touched from its resident set (the kernel's page cache
  // keeps them; a later read pages them in again): a reader that visits a large file once in a
  // while keeps its memory bounded by what it holds at a time.
  void release() const;

 private:
  std::string name_;
  const uint8_t* data_ = nullptr;
  size_t size_ = 0;
};

}  // namespace casg::io
