// whisper's JSON transcripts (openai-whisper / faster-whisper, whisper-timestamped, whisper.cpp
// -ojf) read as word timings, told apart by shape, with errors naming the file and field.
#include <gtest/gtest.h>

#include <functional>

#include "core/error.hpp"
#include "io/transcript.hpp"

using namespace casg::io;

namespace {

const std::string kDir = std::string(CASG_TEST_DATA) + "/transcripts/";

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const casg::Error& e) {
    return e.what();
  }
  return "";
}

void expect_words(const std::vector<Word>& got, const std::vector<Word>& want) {
  ASSERT_EQ(got.size(), want.size());
  for (size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(got[i].text, want[i].text) << i;
    EXPECT_DOUBLE_EQ(got[i].start, want[i].start) << i;
    EXPECT_DOUBLE_EQ(got[i].end, want[i].end) << i;
  }
}

TEST(WhisperTranscript, SegmentWordsLoseTheirLeadingSpaces) {
  expect_words(
      load_transcript(kDir + "whisper.json"),
      {{"Hello", 0.0, 0.42}, {"there.", 0.42, 1.2}, {"I", 1.5, 1.62}, {"think", 1.62, 1.98}, {"so.", 1.98, 2.4}});
}

TEST(WhisperTranscript, WhisperTimestampedNamesTheWordText) {
  expect_words(load_transcript(kDir + "whisper_timestamped.json"), {{"Hello", 0.0, 0.42}, {"there.", 0.42, 1.2}});
}

TEST(WhisperTranscript, WhisperCppTokensJoinIntoWords) {
  // " Hel" + "lo" is one word; "." joins "there"; [_BEG_] and [_TT_60] are not words.
  expect_words(load_transcript(kDir + "whisper_cpp.json"), {{"Hello", 0.0, 0.42}, {"there.", 0.42, 1.2}});
}

TEST(WhisperTranscript, MalformedOnesNameTheFileAndField) {
  EXPECT_EQ(error_of([] { parse_word_json(R"({"segments": {"words": []}})", "a.json"); }),
            "a.json: \"segments\" must be an array");
  EXPECT_NE(error_of([] {
              parse_word_json(R"({"segments": [{"start": 0, "end": 1, "text": " hi"}]})", "b.json");
            }).find("b.json: segments[0]: no \"words\" array (run whisper with word timestamps"),
            std::string::npos);
  EXPECT_EQ(error_of([] {
              parse_word_json(R"({"segments": [{"words": []}, {"words": [{"word": " a", "start": 0, "end": 1},
                                 {"word": " b", "start": "1.0", "end": 2}]}]})",
                              "c.json");
            }),
            "c.json: segments[1].words[1]: needs a number \"start\"");
  EXPECT_EQ(error_of([] { parse_word_json(R"({"segments": [{"words": [{"start": 0, "end": 1}]}]})", "d.json"); }),
            "d.json: segments[0].words[0]: needs a string \"word\"");
  EXPECT_NE(error_of([] {
              parse_word_json(R"({"segments": [{"words": [{"word": " a", "start": 2, "end": 1}]}]})", "e.json");
            }).find("e.json: segments[0].words[0]: bad timing"),
            std::string::npos);
  EXPECT_NE(error_of([] {
              parse_word_json(R"({"transcription": [{"text": " hi"}]})", "f.json");
            }).find("f.json: transcription[0]: no \"tokens\" array"),
            std::string::npos);
  EXPECT_EQ(error_of([] {
              parse_word_json(R"({"transcription": [{"tokens": [{"text": " hi", "offsets": {"from": 0}}]}]})",
                              "g.json");
            }),
            "g.json: transcription[0].tokens[0].offsets: needs a number \"to\"");
  EXPECT_NE(error_of([] { parse_word_json(R"({"text": "no words"})", "h.json"); }).find("h.json: expected an array"),
            std::string::npos);
}

}  // namespace
