// Weight files: safetensors, or a PyTorch zip checkpoint with its pickle (io::WeightFile picks
// by content; built twice, fuzz_safetensors and fuzz_torch, each with its own seed corpus).
// Every tensor accepted is also read in full, as a loader would.
#include "fuzz/fuzz_input.hpp"
#include "io/weights.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = casg::fuzz::write_input("w.bin", casg::fuzz::bytes(data, size));
  casg::fuzz::refuse_cleanly([&] {
    const casg::io::WeightFile w(path);
    for (const std::string& name : w.names()) {
      casg::fuzz::refuse_cleanly([&] { w.get_f32(name); });
      casg::fuzz::refuse_cleanly([&] { w.get_bytes(name); });
    }
  });
  return 0;
}
