// A feature .npy and its JSON sidecar. The input is split at its first NUL byte, so the
// mutator edits the sidecar and the array separately: JSON before it, the .npy after.
#include <cstring>

#include "fuzz/fuzz_input.hpp"
#include "io/npy.hpp"
#include "motion/feature_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view all = casg::fuzz::bytes(data, size);
  const size_t cut = all.find('\0');
  const std::string_view json =
      cut == std::string_view::npos ? std::string_view() : all.substr(0, cut);
  const std::string_view npy = cut == std::string_view::npos ? all : all.substr(cut + 1);
  const auto array = casg::fuzz::write_input("f.npy", npy);
  casg::fuzz::refuse_cleanly([&] { casg::io::read_npy(array); });
  std::filesystem::remove(casg::motion::sidecar_path(array));
  if (!json.empty())
    casg::fuzz::write_input(casg::motion::sidecar_path(array).filename().string(), json);
  casg::fuzz::refuse_cleanly([&] { casg::motion::load_features(array, 4, 1.0 / 30); });
  return 0;
}
