// A training cache's index.json over fixed, valid clip files (fuzz/corpus/cache_files, a tiny
// cache `casg data prepare` wrote): the index is what a damaged or hand-edited cache changes.
#include "fuzz/fuzz_input.hpp"
#include "train/cache.hpp"

#ifndef CASG_FUZZ_CACHE_FILES
#error "CASG_FUZZ_CACHE_FILES names the folder of the seed cache's clip files"
#endif

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::filesystem::path dir = [] {
    const auto d = casg::fuzz::scratch() / "cache";
    std::filesystem::copy(CASG_FUZZ_CACHE_FILES, d,
                          std::filesystem::copy_options::recursive |
                              std::filesystem::copy_options::overwrite_existing);
    return d;
  }();
  std::ofstream(dir / "index.json", std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data), std::streamsize(size));
  casg::fuzz::refuse_cleanly([&] { casg::train::load_cache(dir); });
  return 0;
}
