// Transcripts: BEAT's TextGrid (bundled in data/beat2), short-format TextGrid, JSON, whisper's
// JSON, plain text, and line-numbered errors for malformed input.
#include <gtest/gtest.h>

#include "core/error.hpp"
#include "io/transcript.hpp"
#include "tests/error_of.hpp"
#include "tests/io/expect_words.hpp"

using namespace casg::io;
using casg::test::error_of;
using casg::test::expect_words;

namespace {
const std::string kDir = std::string(CASG_TEST_DATA) + "/transcripts/";
}  // namespace

TEST(Transcript, BeatTextGridWordsTier) {
  const auto words =
      load_transcript(std::string(CASG_SOURCE_DIR) + "/data/beat2/2_scott_0_1_1.TextGrid");
  ASSERT_GT(words.size(), 100u);
  EXPECT_EQ(words[0].text, "the");
  EXPECT_DOUBLE_EQ(words[0].start, 1.42);
  EXPECT_DOUBLE_EQ(words[0].end, 1.52);
  EXPECT_EQ(words[1].text, "first");
  for (size_t i = 1; i < words.size(); ++i) EXPECT_GE(words[i].start, words[i - 1].end - 1e-9);
}

TEST(Transcript, ShortFormatPicksWordsTierAndUnquotes) {
  const auto words = load_transcript(kDir + "short.TextGrid");
  ASSERT_EQ(words.size(), 2u);  // the empty pause interval is dropped
  EXPECT_EQ(words[0].text, "say \"hi\"");
  EXPECT_DOUBLE_EQ(words[0].start, 0.4);
  EXPECT_EQ(words[1].text, "there");
  EXPECT_DOUBLE_EQ(words[1].end, 2.5);
}

TEST(Transcript, JsonAndPlainText) {
  const auto j = load_transcript(kDir + "words.json");
  ASSERT_EQ(j.size(), 2u);
  EXPECT_EQ(j[1].text, "world");
  EXPECT_DOUBLE_EQ(j[1].end, 1.25);
  const auto t = load_transcript(kDir + "plain.txt");
  ASSERT_EQ(t.size(), 6u);
  EXPECT_EQ(t[1].text, "world,");
  EXPECT_EQ(t[5].text, "text.");
  EXPECT_EQ(t[0].start, kUntimed);
  EXPECT_EQ(parse_word_json(R"({"words": [{"word": "a", "start": 0, "end": 1}]})", "x.json").size(),
            1u);
}

TEST(Transcript, MalformedFilesGiveLineNumbers) {
  const std::string tg =
      "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\nxmin = 0\nxmax = oops\n";
  EXPECT_NE(error_of([&] { parse_textgrid(tg, "a.TextGrid"); }).find("a.TextGrid:4:"),
            std::string::npos);
  const std::string cut =
      "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\nxmin = 0\nxmax = 1\ntiers? "
      "<exists>\n"
      "size = 1\nitem []:\n item [1]:\n class = \"IntervalTier\"\n name = \"words\"\n xmin = 0\n"
      " xmax = 1\n intervals: size = 2\n intervals [1]:\n xmin = 0\n xmax = 1\n text = \"a\"\n";
  const std::string msg = error_of([&] { parse_textgrid(cut, "b.TextGrid"); });
  EXPECT_NE(msg.find("b.TextGrid:17: file ends early"), std::string::npos) << msg;
  EXPECT_NE(error_of([&] {
              parse_textgrid("File type = \"ooTextFile\"\n\"x", "c.TextGrid");
            }).find("c.TextGrid:2: unterminated string"),
            std::string::npos);
  EXPECT_NE(error_of([&] {
              parse_word_json("[\n{\"word\": \"a\",\n \"start\": }]", "d.json");
            }).find("d.json:3:"),
            std::string::npos);
  EXPECT_NE(error_of([&] {
              parse_word_json(R"([{"word": "a", "start": 2, "end": 1}])", "e.json");
            }).find("e.json: word 0: bad timing"),
            std::string::npos);
  EXPECT_NE(error_of([&] { load_transcript(kDir + "words.json.missing"); }).find("no such file"),
            std::string::npos);
  // Found by fuzz_transcript: a number too large for a double escaped as nlohmann's own
  // out_of_range exception, without the file's name.
  EXPECT_NE(error_of([&] {
              parse_word_json("[[[[[44444444444444e444     44444445n", "f.json");
            }).find("f.json: bad JSON: [json.exception.out_of_range.406] number overflow"),
            std::string::npos);
}

// whisper's JSON transcripts (openai-whisper / faster-whisper, whisper-timestamped, whisper.cpp
// -ojf), told apart by shape, with errors naming the file and field.
TEST(WhisperTranscript, SegmentWordsLoseTheirLeadingSpaces) {
  expect_words(load_transcript(kDir + "whisper.json"), {{"Hello", 0.0, 0.42},
                                                        {"there.", 0.42, 1.2},
                                                        {"I", 1.5, 1.62},
                                                        {"think", 1.62, 1.98},
                                                        {"so.", 1.98, 2.4}});
}

TEST(WhisperTranscript, WhisperTimestampedNamesTheWordText) {
  expect_words(load_transcript(kDir + "whisper_timestamped.json"),
               {{"Hello", 0.0, 0.42}, {"there.", 0.42, 1.2}});
}

TEST(WhisperTranscript, WhisperCppTokensJoinIntoWords) {
  // " Hel" + "lo" is one word; "." joins "there"; [_BEG_] and [_TT_60] are not words.
  expect_words(load_transcript(kDir + "whisper_cpp.json"),
               {{"Hello", 0.0, 0.42}, {"there.", 0.42, 1.2}});
}

TEST(WhisperTranscript, MalformedOnesNameTheFileAndField) {
  EXPECT_EQ(error_of([] { parse_word_json(R"({"segments": {"words": []}})", "a.json"); }),
            "a.json: \"segments\" must be an array");
  EXPECT_NE(error_of([] {
              parse_word_json(R"({"segments": [{"start": 0, "end": 1, "text": " hi"}]})", "b.json");
            }).find("b.json: segments[0]: no \"words\" array (run whisper with word timestamps"),
            std::string::npos);
  EXPECT_EQ(error_of([] {
              parse_word_json(
                  R"({"segments": [{"words": []}, {"words": [{"word": " a", "start": 0, "end": 1},
                                 {"word": " b", "start": "1.0", "end": 2}]}]})",
                  "c.json");
            }),
            "c.json: segments[1].words[1]: needs a number \"start\"");
  EXPECT_EQ(error_of([] {
              parse_word_json(R"({"segments": [{"words": [{"start": 0, "end": 1}]}]})", "d.json");
            }),
            "d.json: segments[0].words[0]: needs a string \"word\"");
  EXPECT_NE(error_of([] {
              parse_word_json(
                  R"({"segments": [{"words": [{"word": " a", "start": 2, "end": 1}]}]})", "e.json");
            }).find("e.json: segments[0].words[0]: bad timing"),
            std::string::npos);
  EXPECT_NE(error_of([] {
              parse_word_json(R"({"transcription": [{"text": " hi"}]})", "f.json");
            }).find("f.json: transcription[0]: no \"tokens\" array"),
            std::string::npos);
  EXPECT_EQ(error_of([] {
              parse_word_json(
                  R"({"transcription": [{"tokens": [{"text": " hi", "offsets": {"from": 0}}]}]})",
                  "g.json");
            }),
            "g.json: transcription[0].tokens[0].offsets: needs a number \"to\"");
  EXPECT_NE(error_of([] {
              parse_word_json(R"({"text": "no words"})", "h.json");
            }).find("h.json: expected an array"),
            std::string::npos);
}

TEST(Transcript, WrittenTextGridReadsBackExactly) {
  const std::vector<Word> words = {
      {"say \"hi\"", 0.1234567890123, 0.4}, {"café", 0.4, 0.95}, {"there", 0.9, 2.0}};
  EXPECT_NE(error_of([&] {
              format_textgrid(words, 2.5, "o.TextGrid");
            }).find("o.TextGrid: word 2 'there'"),
            std::string::npos);  // it overlaps the word before
  const std::vector<Word> ok = {
      {"say \"hi\"", 0.1234567890123, 0.4}, {"café", 0.4, 1.0 / 3 + 0.5}, {"there", 0.9, 2.5}};
  const auto back = parse_textgrid(format_textgrid(ok, 2.5, "o.TextGrid"), "o.TextGrid");
  expect_words(back, ok);
  for (size_t i = 0; i < ok.size(); ++i)  // 17 digits: the same doubles, not just near
    EXPECT_TRUE(back[i].start == ok[i].start && back[i].end == ok[i].end) << i;
  EXPECT_NE(error_of([] {
              format_textgrid({{"x", kUntimed, kUntimed}}, 1, "o.TextGrid");
            }).find("untimed"),
            std::string::npos);
  EXPECT_NE(error_of([] { format_textgrid({}, 0, "o.TextGrid"); }).find("positive duration"),
            std::string::npos);
}
