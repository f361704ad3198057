#pragma once
// What every harness shares: the bytes as a file (most casg readers take a path, and read it
// through the same limits as a user's file), and the rule that casg::Error is the only
// acceptable way to refuse an input. Anything else (a crash, a sanitizer report, another
// exception type such as std::bad_alloc, a leak) is a finding.
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

#include "core/error.hpp"

namespace casg::fuzz {

inline std::string_view bytes(const uint8_t* data, size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

// A scratch folder per process (libFuzzer's -jobs run several), emptied on each input.
inline std::filesystem::path scratch() {
  static const std::filesystem::path dir = [] {
    auto d = std::filesystem::temp_directory_path() / ("casg_fuzz_" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

inline std::filesystem::path write_input(const std::string& name, std::string_view content) {
  const auto p = scratch() / name;
  std::ofstream(p, std::ios::binary | std::ios::trunc)
      .write(content.data(), std::streamsize(content.size()));
  return p;
}

// Runs f; a casg::Error is a clean refusal.
template <class F>
void refuse_cleanly(F&& f) {
  try {
    f();
  } catch (const casg::Error&) {
  }
}

}  // namespace casg::fuzz
