// Model configs: casg's own config.json, and the Hugging Face configs of WavLM and CLIP's text
// tower read from the same bytes.
#include "fuzz/fuzz_input.hpp"
#include "model/clip_text.hpp"
#include "model/config.hpp"
#include "model/wavlm.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = casg::fuzz::write_input("config.json", casg::fuzz::bytes(data, size));
  casg::fuzz::refuse_cleanly([&] { casg::model::load_config(path); });
  casg::fuzz::refuse_cleanly([&] { casg::model::read_wavlm_config(path.parent_path()); });
  casg::fuzz::refuse_cleanly([&] { casg::model::read_clip_text_config(path); });
  return 0;
}
