#include "io/atomic_file.hpp"

#include <unistd.h>

#include <sstream>

#include "core/error.hpp"
#include "io/run_files.hpp"

namespace casg::io {

AtomicFile::AtomicFile(std::filesystem::path path)
    : path_(std::move(path)),
      temp_(path_.string() + ".tmp." + std::to_string(::getpid())) {
  check_output_file(path_);
  out_.open(temp_, std::ios::binary | std::ios::trunc);
  check(out_.good(), path_.string() + ": cannot open for writing");
}

AtomicFile::~AtomicFile() {
  if (committed_) return;
  out_.close();
  std::error_code ec;
  std::filesystem::remove(temp_, ec);
}

void AtomicFile::commit() {
  out_.flush();
  check(out_.good(), path_.string() + ": write failed");
  out_.close();
  std::error_code ec;
  std::filesystem::rename(temp_, path_, ec);
  check(!ec, path_.string() + ": cannot rename temp file: " + ec.message());
  committed_ = true;
}

void write_file_atomic(const std::filesystem::path& path, std::string_view bytes) {
  AtomicFile file(path);
  file.stream().write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  file.commit();
}

std::string read_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  check(in.good(), path.string() + ": cannot open");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace casg::io
