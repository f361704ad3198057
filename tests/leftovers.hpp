#pragma once
// Whether a run left a temp file or directory of `target` ("<target>.tmp.<pid>", the
// "<target>.partial" of a resumable one, or the "<target>.old.<pid>" an output directory moves
// aside) beside it.
#include <filesystem>
#include <string>

namespace casg::test {

inline bool has_leftovers(const std::filesystem::path& target) {
  const std::filesystem::path dir = target.parent_path().empty() ? "." : target.parent_path();
  if (!std::filesystem::is_directory(dir)) return false;
  const std::string name = target.filename().string();
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    const std::string n = e.path().filename().string();
    if (n.rfind(name + ".tmp", 0) == 0 || n == name + ".partial" || n.rfind(name + ".old.", 0) == 0)
      return true;
  }
  return false;
}

}  // namespace casg::test
