#pragma once
// Speech from text with espeak-ng (libespeak-ng, in process), and the words' timing from its
// own synthesis events, not from a guess at the audio: a word spans from the sample espeak-ng
// reports for its WORD event to the next word's (or its clause's end), less the synthesiser's
// silence (samples below -60 dBFS) at its head and tail. So an utterance's lead-in and a stop
// consonant's closure are not in the word, and the pauses between words are pauses in the
// TextGrid.
//
// espeak-ng keeps one synthesiser per process: the calls are serialised here.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "io/transcript.hpp"

namespace casg::tts {

inline constexpr int kMinRate = 80, kMaxRate = 450;  // words per minute, as espeak-ng -s
inline constexpr int kMaxPitch = 99;                 // espeak-ng -p: 0-99, 50 normal
// One utterance's bound, about 11 minutes of speech at the default rate: longer text is split
// into lines by the caller, not synthesised into one clip of unbounded length.
inline constexpr size_t kMaxWords = 2000;

struct Voice {
  std::string name = "en";  // espeak-ng -v: a language or voice name, +variant ("en-us+f3")
  int rate = 175;
  int pitch = 50;
};

struct Speech {
  std::vector<int16_t> samples;  // mono, at sample_rate
  int sample_rate = 0;
  std::vector<io::Word> words;  // in seconds; each word's text as the input spells it
  double seconds() const { return double(samples.size()) / sample_rate; }
};

// Each block of samples as espeak-ng makes it (for a stream), before speak() returns.
using SampleSink = std::function<void(const int16_t* samples, size_t n)>;

class Espeak {
 public:
  // Fails naming --voice for a voice espeak-ng does not have, and says what to install when
  // espeak-ng's data cannot be loaded.
  explicit Espeak(const Voice& voice);
  int sample_rate() const { return rate_; }
  const Voice& voice() const { return voice_; }

  // One utterance: UTF-8 text (else an error naming `name`, the text's source), at least one
  // word, at most kMaxWords whitespace-separated words.
  Speech speak(const std::string& text, const std::string& name, const SampleSink& sink = {}) const;

 private:
  Voice voice_;
  int rate_ = 0;
};

}  // namespace casg::tts
