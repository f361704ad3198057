// espeak-ng's speech and its words' times (tts/espeak.hpp): each word starts where espeak-ng's
// event puts it, and that is where the audio starts to carry the word's energy, within 30 ms.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "tests/error_of.hpp"
#include "tts/espeak.hpp"

using casg::test::error_of;
using namespace casg;

namespace {

// RMS of 5 ms frames, and the 30 ms the issue allows.
constexpr double kFrameS = 0.005, kToleranceS = 0.030;
constexpr double kVoiced = 0.003;  // RMS of full scale (-50 dBFS): below it a frame is silence

std::vector<double> frame_rms(const tts::Speech& s) {
  const size_t hop = size_t(kFrameS * s.sample_rate);
  std::vector<double> rms;
  for (size_t at = 0; at + hop <= s.samples.size(); at += hop) {
    double sum = 0;
    for (size_t i = at; i < at + hop; ++i) sum += std::pow(s.samples[i] / 32768.0, 2);
    rms.push_back(std::sqrt(sum / double(hop)));
  }
  return rms;
}

// Each word's start against the energy: the first voiced frame at or after it comes within
// 30 ms (the word is not timed early), and a word after a pause (100 ms of silence) has no
// voiced frame between the pause and 30 ms before its start (it is not timed late).
void expect_starts_on_energy(const tts::Speech& s, const std::string& what) {
  const std::vector<double> rms = frame_rms(s);
  auto frame = [&](double t) { return std::clamp<long>(long(t / kFrameS), 0, long(rms.size())); };
  int after_pause = 0;
  for (const io::Word& w : s.words) {
    long f = frame(w.start);
    while (f < long(rms.size()) && rms[size_t(f)] < kVoiced) ++f;
    EXPECT_LE(f * kFrameS - w.start, kToleranceS) << what << ": '" << w.text << "' at " << w.start;
    const long before = frame(w.start - kToleranceS);
    bool pause = before >= long(0.1 / kFrameS);
    for (long g = before - long(0.1 / kFrameS); pause && g < before; ++g)
      pause = g >= 0 && rms[size_t(g)] < kVoiced;
    if (!pause) continue;
    ++after_pause;
    for (long g = before; g < frame(w.start); ++g)
      EXPECT_LT(rms[size_t(g)], kVoiced) << what << ": '" << w.text << "' starts late";
  }
  EXPECT_GT(after_pause, 0) << what << ": no word after a pause was checked";
}

}  // namespace

TEST(Espeak, WordsStartWhereTheirEnergyStartsForTwoVoices) {
  const std::string sentences[] = {
      "Hello, and welcome. This is casg, a gesture generator.",
      "When I say something important, I move my hands. Then I pause, and start again.",
      "Café über naïve: the words keep their spelling, and 123 is one word."};
  for (const char* voice : {"en-us", "en-gb+f3"}) {
    const tts::Espeak tts({voice, 175, 50});
    for (const std::string& text : sentences) {
      const tts::Speech s = tts.speak(text, "t");
      ASSERT_GT(s.words.size(), 5u);
      for (size_t i = 1; i < s.words.size(); ++i) {
        EXPECT_GE(s.words[i].start, s.words[i - 1].end) << i;
        EXPECT_GT(s.words[i].end, s.words[i].start) << i;
      }
      EXPECT_LE(s.words.back().end, s.seconds());
      expect_starts_on_energy(s, std::string(voice) + ": " + text);
    }
  }
}

TEST(Espeak, WordsAreSpelledAsTheInputSpellsThem) {
  const tts::Espeak tts({"en", 175, 50});
  const tts::Speech s = tts.speak("Café über, naïve 123 words!", "t");
  std::vector<std::string> got;
  for (const io::Word& w : s.words) got.push_back(w.text);
  EXPECT_EQ(got, (std::vector<std::string>{"Café", "über", "naïve", "123", "words"}));
}

TEST(Espeak, StreamedBlocksAreTheSpeech) {
  const tts::Espeak tts({"en", 200, 60});
  std::vector<int16_t> blocks;
  int calls = 0;
  const tts::Speech s = tts.speak("One block after another, as the speech is made.", "t",
                                  [&](const int16_t* x, size_t n) {
                                    blocks.insert(blocks.end(), x, x + n);
                                    ++calls;
                                  });
  EXPECT_GT(calls, 1);
  EXPECT_EQ(blocks, s.samples);
}

TEST(Espeak, BadTextAndVoicesAreOneLineEach) {
  EXPECT_NE(error_of([] {
              tts::Espeak({"no-such-voice", 175, 50});
            }).find("--voice 'no-such-voice': espeak-ng has no such voice"),
            std::string::npos);
  const tts::Espeak tts({"en", 175, 50});
  EXPECT_NE(error_of([&] { tts.speak("  \t ", "in.txt:3"); }).find("in.txt:3: no text to speak"),
            std::string::npos);
  EXPECT_NE(
      error_of([&] { tts.speak("... ,!? --", "in.txt:4"); }).find("in.txt:4: no words to speak"),
      std::string::npos);
  EXPECT_NE(
      error_of([&] { tts.speak("caf\xE9 au lait", "in.txt:5"); }).find("in.txt:5:1: not UTF-8"),
      std::string::npos);
  std::string many;
  for (int i = 0; i < 10000; ++i) many += "word ";
  EXPECT_NE(error_of([&] {
              tts.speak(many, "in.txt:6");
            }).find("in.txt:6: 10000 words; one utterance takes at most 2000"),
            std::string::npos);
  const std::string err = error_of([&] { tts.speak("... ,!? --", "x"); });
  EXPECT_EQ(err.find('\n'), std::string::npos) << err;
}

TEST(Espeak, ThrowingSinkStopsTheSynthesisAndReachesTheCaller) {
  const tts::Espeak tts({"en", 175, 50});
  EXPECT_NE(error_of([&] {
              tts.speak("A long sentence that espeak makes in several blocks of samples.", "t",
                        [](const int16_t*, size_t) { casg::fail("stdout: closed pipe"); });
            }).find("stdout: closed pipe"),
            std::string::npos);
  EXPECT_FALSE(tts.speak("Still speaking afterwards.", "t").words.empty());
}
