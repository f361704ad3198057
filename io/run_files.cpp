#include "io/run_files.hpp"

#include <unistd.h>

#include <cctype>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "io/atomic_file.hpp"

namespace casg::io {

namespace fs = std::filesystem;

namespace {

struct Declared {
  bool open = false;
  std::vector<fs::path> files, folders, output_folders;  // absolute, lexically normal
};

std::mutex& declared_mutex() {
  static std::mutex m;
  return m;
}

Declared& declared() {
  static Declared d;
  return d;
}

// Symlinks resolved where they exist, so an alias names the same place.
fs::path resolved(const fs::path& p) {
  std::error_code ec;
  const fs::path r = fs::weakly_canonical(fs::absolute(p), ec);
  return ec ? fs::absolute(p).lexically_normal() : r;
}

// `inner` is `outer` or lies below it (both resolved).
bool is_within(const fs::path& inner, const fs::path& outer) {
  auto it = inner.begin();
  for (auto ot = outer.begin(); ot != outer.end(); ++ot, ++it) {
    if (ot->empty()) continue;  // a trailing separator
    if (it == inner.end() || *it != *ot) return false;
  }
  return true;
}

bool within_any(const fs::path& p, const std::vector<fs::path>& folders) {
  for (const fs::path& f : folders)
    if (is_within(p, f)) return true;
  return false;
}

// The casg folder `file` belongs to (its directory holds a casg marker), or empty.
fs::path casg_folder_of(const fs::path& file) {
  const fs::path dir = file.parent_path();
  std::error_code ec;
  for (const char* marker : {"config.json", "index.json"}) {
    if (!fs::is_regular_file(dir / marker, ec)) continue;
    try {
      const nlohmann::json j = nlohmann::json::parse(read_file(dir / marker));
      if (j.is_object() && j.value("format", std::string()).rfind("casg-", 0) == 0) return dir;
    } catch (const std::exception&) {  // not JSON, or too big: not a casg folder's marker
    }
  }
  return {};
}

}  // namespace

void declare_input(const fs::path& path) {
  if (path.empty() || path == "-") return;
  std::error_code ec;
  const bool folder = fs::is_directory(path, ec);
  std::lock_guard<std::mutex> lock(declared_mutex());
  if (!declared().open) return;
  (folder ? declared().folders : declared().files).push_back(resolved(path));
}

void declare_output_folder(const fs::path& dir) {
  std::lock_guard<std::mutex> lock(declared_mutex());
  if (!declared().open) return;
  declared().output_folders.push_back(resolved(dir));
}

void open_run() {
  std::lock_guard<std::mutex> lock(declared_mutex());
  declared() = Declared();
  declared().open = true;
}

void check_run_files(const std::vector<fs::path>& in, const std::vector<fs::path>& out) {
  for (const fs::path& p : in) declare_input(p);
  std::vector<fs::path> seen;
  for (const fs::path& p : out) {
    if (p.empty() || p == "-") continue;  // an optional output not asked for; stdout
    check_output_file(p);
    const fs::path r = resolved(p);
    for (size_t i = 0; i < seen.size(); ++i)
      check(seen[i] != r, p.string() +
                              ": this run writes it twice (two of its outputs are this "
                              "file): give each output its own path");
    seen.push_back(r);
  }
}

void check_output_file(const fs::path& path) {
  const std::string p = path.string();
  check(!p.empty(), "an output path is empty: give a file name");
  std::error_code ec;
  if (fs::exists(fs::status(path, ec))) {
    check(fs::is_regular_file(fs::status(path, ec)),
          p + ": exists and is not a regular file: refusing to replace it");
    const fs::path r = resolved(path);
    std::lock_guard<std::mutex> lock(declared_mutex());
    const Declared& d = declared();
    for (const fs::path& in : d.files)
      check(!fs::equivalent(in, path, ec),
            p + ": is an input of this run: choose another output path");
    if (d.open && !within_any(r, d.output_folders)) {
      for (const fs::path& folder : d.folders)
        check(!is_within(r, folder), p + ": is a file of " + folder.string() +
                                         ", a folder this run reads: choose another output path");
      const fs::path casg_folder = casg_folder_of(r);
      check(casg_folder.empty(), p + ": is a file of the casg folder " + casg_folder.string() +
                                     " (a model, cache or extractor): choose another output path");
    }
  }
  const fs::path dir = fs::absolute(path).parent_path();
  {
    // A folder the run updates may not exist yet: the run creates it (check_output_dir judged it).
    std::lock_guard<std::mutex> lock(declared_mutex());
    if (!fs::exists(dir, ec) && within_any(resolved(dir), declared().output_folders)) return;
  }
  check(fs::is_directory(dir, ec), p + ": the directory " + dir.string() + " does not exist");
  check(::access(dir.c_str(), W_OK) == 0,
        p + ": the directory " + dir.string() + " is not writable");
}

void check_output_extension(const fs::path& path, const std::vector<std::string>& extensions,
                            const std::string& writer) {
  if (path.empty() || path == "-") return;
  std::string ext = path.extension().string();
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  std::string list;
  for (const std::string& e : extensions) {
    if (ext == e) return;
    list += (list.empty() ? "" : ", ") + e;
  }
  fail(path.string() + ": " + writer + " writes " + list + ", not '" + ext +
       "': choose an output name with one of those extensions");
}

}  // namespace casg::io
