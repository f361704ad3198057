#include "tts/espeak.hpp"

#include <espeak-ng/speak_lib.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <mutex>
#include <sstream>

#include "core/error.hpp"
#include "io/utf8.hpp"

namespace casg::tts {

namespace {

std::mutex g_espeak;  // espeak-ng's synthesiser is one global state
int g_rate = 0;       // its sample rate, once initialised

// Below this an int16 sample is the synthesiser's silence (about -60 dBFS): a word's tail of
// such samples is the pause after it.
constexpr int kSilence = 32;

struct WordEvent {
  int64_t sample;        // where espeak-ng starts the word
  size_t first, length;  // the word's characters in the input (0-based)
};

// What one espeak_Synth call delivers to the callback.
struct Collect {
  std::vector<int16_t> samples;
  std::vector<WordEvent> words;
  std::vector<int64_t> clause_ends;  // END events: the sample where a clause (and its pause) ends
  const SampleSink* sink = nullptr;
  std::exception_ptr error;
};

int on_synth(short* wav, int n, espeak_EVENT* ev) {
  Collect& c = *static_cast<Collect*>(ev->user_data);
  for (; ev->type != espeakEVENT_LIST_TERMINATED; ++ev) {
    if (ev->type == espeakEVENT_WORD && ev->text_position > 0)
      c.words.push_back({ev->sample, size_t(ev->text_position - 1), size_t(ev->length)});
    else if (ev->type == espeakEVENT_END)
      c.clause_ends.push_back(ev->sample);
  }
  if (!wav || n <= 0 || c.error) return c.error ? 1 : 0;
  c.samples.insert(c.samples.end(), wav, wav + n);
  if (c.sink && *c.sink) try {
      (*c.sink)(wav, size_t(n));
    } catch (...) {
      c.error = std::current_exception();
      return 1;  // stops the synthesis; speak() rethrows
    }
  return 0;
}

void initialise() {
  if (g_rate > 0) return;
  const int rate = espeak_Initialize(AUDIO_OUTPUT_SYNCHRONOUS, 0, nullptr, 0);
  check(rate > 0,
        "espeak-ng: cannot load its voice data (Debian: apt-get install espeak-ng-data; or set "
        "ESPEAK_DATA_PATH)");
  espeak_SetSynthCallback(on_synth);
  g_rate = rate;
}

size_t count_words(const std::string& text) {
  std::istringstream in(text);
  size_t n = 0;
  for (std::string w; in >> w;) ++n;
  return n;
}

// The byte offset of each character of UTF-8 text, and one past its end.
std::vector<size_t> char_offsets(const std::string& text) {
  std::vector<size_t> at;
  for (size_t i = 0; i < text.size(); ++i)
    if ((static_cast<unsigned char>(text[i]) & 0xC0) != 0x80) at.push_back(i);
  at.push_back(text.size());
  return at;
}

// espeak-ng reports a number ("123") as several words on overlapping characters: one word of
// the input each, spanning them all.
std::vector<WordEvent> merge_spans(const std::vector<WordEvent>& events) {
  std::vector<WordEvent> words;
  for (const WordEvent& e : events) {
    if (!words.empty() && e.first < words.back().first + words.back().length) {
      WordEvent& w = words.back();
      w.length = std::max(w.first + w.length, e.first + e.length) - w.first;
      continue;
    }
    words.push_back(e);
  }
  return words;
}

// espeak_VOICE::languages: a priority byte, then a language name and its NUL, repeated; a zero
// priority ends it.
bool speaks(const espeak_VOICE& v, const std::string& language) {
  auto lower = [](std::string x) {
    for (char& ch : x) ch = char(std::tolower(static_cast<unsigned char>(ch)));
    return x;
  };
  for (const char* p = v.languages; p && *p; p += std::strlen(p + 1) + 2)
    if (lower(p + 1) == lower(language)) return true;
  return false;
}

// As the espeak-ng command finds -v NAME: a voice's name or file ("gmw/en-GB-x-rp"), else the
// voice for a language ("en-gb"); "+variant" ("en-gb+f3") applies to either.
bool select_voice(const std::string& name) {
  if (name.empty()) return false;
  if (espeak_SetVoiceByName(name.c_str()) == EE_OK) return true;
  const size_t plus = name.find('+');
  const std::string language = name.substr(0, plus);
  espeak_VOICE wanted{};
  wanted.languages = language.c_str();
  if (language.empty() || espeak_SetVoiceByProperties(&wanted) != EE_OK) return false;
  const espeak_VOICE* found = espeak_GetCurrentVoice();
  if (!found || !speaks(*found, language)) return false;  // not a nearest match ("no-" for "no")
  if (plus == std::string::npos) return true;
  return found->identifier &&
         espeak_SetVoiceByName((std::string(found->identifier) + name.substr(plus)).c_str()) ==
             EE_OK;
}

void set_voice(const Voice& v) {
  check(select_voice(v.name),
        "--voice '" + v.name + "': espeak-ng has no such voice (espeak-ng --voices lists them)");
  check(v.rate >= kMinRate && v.rate <= kMaxRate,
        "--rate " + std::to_string(v.rate) + ": espeak-ng speaks " + std::to_string(kMinRate) +
            "-" + std::to_string(kMaxRate) + " words per minute");
  check(v.pitch >= 0 && v.pitch <= kMaxPitch,
        "--pitch " + std::to_string(v.pitch) + ": espeak-ng's pitch is 0-99");
  espeak_SetParameter(espeakRATE, v.rate, 0);
  espeak_SetParameter(espeakPITCH, v.pitch, 0);
}

}  // namespace

Espeak::Espeak(const Voice& voice) : voice_(voice) {
  std::lock_guard<std::mutex> lock(g_espeak);
  initialise();
  set_voice(voice_);
  rate_ = g_rate;
}

Speech Espeak::speak(const std::string& text, const std::string& name,
                     const SampleSink& sink) const {
  io::check_utf8(text, name);
  const size_t n_words = count_words(text);
  check(n_words > 0, name + ": no text to speak");
  check(n_words <= kMaxWords,
        name + ": " + std::to_string(n_words) + " words; one utterance takes at most " +
            std::to_string(kMaxWords) + " (about 11 minutes of speech): split the text into lines");
  std::lock_guard<std::mutex> lock(g_espeak);
  set_voice(voice_);  // another Espeak may have spoken since
  Collect c;
  c.sink = &sink;
  const espeak_ERROR err = espeak_Synth(text.c_str(), text.size() + 1, 0, POS_CHARACTER, 0,
                                        espeakCHARS_UTF8, nullptr, &c);
  if (c.error) std::rethrow_exception(c.error);
  check(err == EE_OK,
        name + ": espeak-ng could not synthesise it (error " + std::to_string(int(err)) + ")");

  const std::vector<size_t> at = char_offsets(text);
  const std::vector<WordEvent> events = merge_spans(c.words);
  check(!events.empty(), name + ": no words to speak (only punctuation or symbols?)");
  Speech s;
  s.sample_rate = rate_;
  const int64_t total = int64_t(c.samples.size());
  for (size_t i = 0; i < events.size(); ++i) {
    const WordEvent& e = events[i];
    int64_t start = std::clamp<int64_t>(e.sample, 0, total);
    // The next word's start, or the end of this word's clause if that comes first.
    int64_t boundary = i + 1 < events.size() ? events[i + 1].sample : total;
    for (int64_t end : c.clause_ends)
      if (end > start && end < boundary) boundary = end;
    boundary = std::clamp<int64_t>(boundary, start, total);
    auto silent = [&](int64_t k) { return std::abs(int(c.samples[size_t(k)])) < kSilence; };
    int64_t first = start, end = boundary;
    while (first < end && silent(first)) ++first;
    while (end > first && silent(end - 1)) --end;
    if (end > first)
      start = first;  // else a word of silence keeps its whole span
    else
      end = boundary;
    if (end == start) continue;  // nothing to time (a word espeak-ng made no sound for)
    const size_t a = at[std::min(e.first, at.size() - 1)],
                 b = at[std::min(e.first + e.length, at.size() - 1)];
    std::string spelled = text.substr(a, b - a);
    spelled.erase(spelled.find_last_not_of(" \t\r\n") + 1);  // a merged span may reach a space
    s.words.push_back({spelled, double(start) / rate_, double(end) / rate_});
  }
  check(!s.words.empty(), name + ": no words to speak (only punctuation or symbols?)");
  s.samples = std::move(c.samples);
  return s;
}

}  // namespace casg::tts
