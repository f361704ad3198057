// Audio files: libsndfile's decoding as load_audio drives it (limits, truncation, non-finite
// samples), and the --stream reader (libsndfile read incrementally, libsoxr resampling to
// 16 kHz) on the same bytes.
#include "fuzz/fuzz_input.hpp"
#include "io/audio.hpp"
#include "io/audio_stream.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = casg::fuzz::write_input("in.wav", casg::fuzz::bytes(data, size));
  casg::fuzz::refuse_cleanly([&] { casg::io::load_audio(path); });
  casg::fuzz::refuse_cleanly([&] {
    casg::io::AudioStream s(path.string(), 16000);
    while (!s.next(4096).empty()) {
    }
  });
  return 0;
}
