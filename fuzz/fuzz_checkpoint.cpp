// Training checkpoints: a safetensors file whose "train.state_json" tensor holds the scalar
// state; loaded as --resume loads it.
#include "fuzz/fuzz_input.hpp"
#include "train/checkpoint.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = casg::fuzz::write_input("ckpt.safetensors", casg::fuzz::bytes(data, size));
  casg::fuzz::refuse_cleanly([&] { casg::train::load_checkpoint(path); });
  return 0;
}
