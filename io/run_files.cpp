#include "io/run_files.hpp"

#include <unistd.h>

#include <mutex>
#include <vector>

#include "core/error.hpp"

namespace casg::io {

namespace fs = std::filesystem;

namespace {

std::mutex& inputs_mutex() {
  static std::mutex m;
  return m;
}

std::vector<fs::path>& inputs() {
  static std::vector<fs::path> v;
  return v;
}

}  // namespace

void declare_input(const fs::path& path) {
  if (path.empty() || path == "-") return;
  std::lock_guard<std::mutex> lock(inputs_mutex());
  inputs().push_back(fs::absolute(path));
}

void check_run_files(const std::vector<fs::path>& in, const std::vector<fs::path>& out) {
  for (const fs::path& p : in) declare_input(p);
  for (const fs::path& p : out)
    if (!p.empty() && p != "-") check_output_file(p);
}

void check_output_file(const fs::path& path) {
  const std::string p = path.string();
  std::error_code ec;
  if (fs::exists(fs::status(path, ec))) {
    check(fs::is_regular_file(fs::status(path, ec)),
          p + ": exists and is not a regular file: refusing to replace it");
    std::lock_guard<std::mutex> lock(inputs_mutex());
    for (const fs::path& in : inputs())
      check(!fs::equivalent(in, path, ec),
            p + ": is an input of this run: choose another output path");
  }
  const fs::path dir = fs::absolute(path).parent_path();
  check(fs::is_directory(dir, ec), p + ": the directory " + dir.string() + " does not exist");
  check(::access(dir.c_str(), W_OK) == 0,
        p + ": the directory " + dir.string() + " is not writable");
}

}  // namespace casg::io
