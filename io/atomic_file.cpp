#include "io/atomic_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cstdlib>

#include "core/env.hpp"
#include "core/error.hpp"
#include "io/run_files.hpp"
#include "io/temp_cleanup.hpp"

namespace casg::io {

AtomicFile::AtomicFile(std::filesystem::path path)
    : path_(std::move(path)), temp_(path_.string() + ".tmp." + std::to_string(::getpid())) {
  check_output_file(path_);
  slot_ = register_temp(temp_);
  out_.open(temp_, std::ios::binary | std::ios::trunc);
  if (!out_.good()) unregister_temp(slot_);
  check(out_.good(), path_.string() + ": cannot open for writing");
}

AtomicFile::~AtomicFile() {
  unregister_temp(slot_);
  if (committed_) return;
  out_.close();
  std::error_code ec;
  std::filesystem::remove(temp_, ec);
}

void AtomicFile::commit() {
  out_.flush();
  check(out_.good(), path_.string() + ": write failed");
  out_.close();
  sync_file(temp_);
  std::error_code ec;
  std::filesystem::rename(temp_, path_, ec);
  check(!ec, path_.string() + ": cannot rename temp file: " + ec.message());
  unregister_temp(slot_);
  slot_ = -1;
  committed_ = true;
  sync_directory(std::filesystem::absolute(path_).parent_path());
}

void sync_file(const std::filesystem::path& file) {
  const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
  const bool ok = fd >= 0 && ::fsync(fd) == 0;
  if (fd >= 0) ::close(fd);
  check(ok, file.string() + ": cannot write it to disk (fsync failed)");
}

void sync_directory(const std::filesystem::path& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

void write_file_atomic(const std::filesystem::path& path, std::string_view bytes) {
  AtomicFile file(path);
  file.stream().write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  file.commit();
}

uint64_t max_input_bytes() {
  // 2 GiB by default; at most 1 PiB, so that no value stands for "no limit".
  static const uint64_t limit =
      uint64_t(env_integer("CASG_MAX_INPUT_BYTES", 1, 1LL << 50, 1LL << 31));
  return limit;
}

std::string read_file(const std::filesystem::path& path) {
  namespace fs = std::filesystem;
  const std::string name = path.string();
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  check(fs::exists(st), name + ": cannot open (no such file)");
  check(fs::is_regular_file(st) || fs::is_fifo(st), name + ": not a regular file");
  const uint64_t limit = max_input_bytes();
  const std::string too_big = name + ": larger than " + std::to_string(limit) +
                              " bytes (CASG_MAX_INPUT_BYTES raises the limit)";
  std::string out;
  if (fs::is_regular_file(st)) {
    const uintmax_t size = fs::file_size(path, ec);
    check(!ec, name + ": cannot read its size: " + ec.message());
    check(size <= limit, too_big);
    out.reserve(size_t(size));
  }
  std::ifstream in(path, std::ios::binary);
  check(in.good(), name + ": cannot open");
  char block[1 << 16];
  while (in.read(block, sizeof block) || in.gcount() > 0) {
    out.append(block, size_t(in.gcount()));
    check(out.size() <= limit, too_big);  // a pipe, or a file that grew while read
  }
  return out;
}

}  // namespace casg::io
