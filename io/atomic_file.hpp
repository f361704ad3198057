#pragma once
// Output files appear whole or not at all: write to "<path>.tmp.<pid>", then rename. The
// constructor applies io/run_files.hpp's policy (no directory, device or input of the run);
// SIGINT/SIGTERM/SIGHUP remove the temp file (io/temp_cleanup.hpp).
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

namespace casg::io {

class AtomicFile {
 public:
  explicit AtomicFile(std::filesystem::path path);
  ~AtomicFile();  // removes the temp file unless commit() ran
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  std::ofstream& stream() { return out_; }
  const std::filesystem::path& temp_path() const { return temp_; }
  void commit();  // flush, check the stream, fsync, rename over the target, fsync the folder

 private:
  std::filesystem::path path_, temp_;
  std::ofstream out_;
  bool committed_ = false;
  int slot_ = -1;  // io/temp_cleanup.hpp: removed if a signal ends the process first
};

// fsync of a file's data, or of a directory's entries: the writers call it on the temp file
// before the rename and on the folder after it, so a finished output survives a power loss.
// A file that cannot be synced is an error naming it; a folder whose file system cannot sync
// directories is left as it is.
void sync_file(const std::filesystem::path& file);
void sync_directory(const std::filesystem::path& dir);

// Whole-file convenience for small outputs.
void write_file_atomic(const std::filesystem::path& path, std::string_view bytes);

// The most bytes read_file takes: 2 GiB, or the environment's CASG_MAX_INPUT_BYTES.
uint64_t max_input_bytes();
// A whole regular file (or pipe) of at most max_input_bytes(); a device (/dev/zero), a directory
// or anything larger fails naming the file, before reading it (a pipe: once past the limit).
std::string read_file(const std::filesystem::path& path);

}  // namespace casg::io
