// Transcripts: Praat TextGrid (long and short text formats) and word-timing JSON (casg's lists,
// whisper's segments, whisper.cpp's tokens, TTS engines' word events and Polly's JSON Lines).
#include "fuzz/fuzz_input.hpp"
#include "io/transcript.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(casg::fuzz::bytes(data, size));
  casg::fuzz::refuse_cleanly([&] { casg::io::parse_textgrid(text, "fuzz.TextGrid"); });
  casg::fuzz::refuse_cleanly([&] { casg::io::parse_word_json(text, "fuzz.json"); });
  casg::fuzz::refuse_cleanly([&] { casg::io::parse_plain_text(text); });
  return 0;
}
