// Word timings from TTS engines (io/tts_words.hpp): Polly's speech marks, Azure's and edge-tts's
// word boundaries, ElevenLabs' character alignment, Google's SSML timepoints, each in the shape
// its vendor documents (tests/data/transcripts/), with errors naming the file and field.
#include <gtest/gtest.h>

#include "io/transcript.hpp"
#include "io/tts_words.hpp"
#include "tests/error_of.hpp"
#include "tests/io/expect_words.hpp"

using namespace casg::io;
using casg::test::error_of;
using casg::test::expect_words;

namespace {
const std::string kDir = std::string(CASG_TEST_DATA) + "/transcripts/";
}  // namespace

TEST(TtsTranscript, PollyWordMarksEndAtTheNextWordAndTheLastViseme) {
  // Sentence and viseme marks are not words; "lamb" ends at the final "sil" viseme.
  expect_words(load_transcript(kDir + "polly_marks.jsonl"), {{"Mary", 0.006, 0.373},
                                                             {"had", 0.373, 0.604},
                                                             {"a", 0.604, 0.643},
                                                             {"little", 0.643, 0.882},
                                                             {"lamb", 0.882, 1.1}});
}

TEST(TtsTranscript, PollySsmlMarksAreTheWordsWhenNoWordMarksAre) {
  expect_words(load_transcript(kDir + "polly_ssml_marks.json"),
               {{"Hello", 0.125, 0.562}, {"world", 0.562, 0.562 + kOpenWordSeconds}});
  // A JSON Lines file of one line holds one object, not an array.
  expect_words(
      parse_word_json("{\"time\": 40, \"type\": \"word\", \"value\": \"one\"}\n", "o.jsonl"),
      {{"one", 0.04, 0.04 + kOpenWordSeconds}});
  // With word marks present, an ssml mark is not a word.
  expect_words(parse_word_json(R"([{"time": 10, "type": "ssml", "value": "m1"},
                                  {"time": 20, "type": "word", "value": "hi"}])",
                               "a.json"),
               {{"hi", 0.02, 0.02 + kOpenWordSeconds}});
}

TEST(TtsTranscript, AzureAndEdgeTtsBoundariesInTicks) {
  expect_words(load_transcript(kDir + "azure_word_boundaries.json"),
               {{"Hello", 0.05, 0.375}, {"world", 0.4875, 0.8875}});
  expect_words(load_transcript(kDir + "edge_tts_boundaries.json"),
               {{"Hello", 0.1, 0.425}, {"World", 0.45, 0.8375}});
  // The C# SDK's Duration is a TimeSpan, which System.Text.Json writes as text.
  expect_words(parse_word_json(R"([{"Text": "x", "AudioOffset": 5000000,
                                   "Duration": "00:00:00.2500000", "BoundaryType": "Word"}])",
                               "t"),
               {{"x", 0.5, 0.75}});
  EXPECT_EQ(error_of([] {
              parse_word_json(R"([{"Text": "x", "AudioOffset": 0, "Duration": "soon"}])", "u");
            }),
            "u: boundary 0: \"Duration\": \"soon\" is not a duration (ticks, or a TimeSpan "
            "\"hh:mm:ss.fffffff\")");
  // No boundary type at all: every event is a word.
  expect_words(parse_word_json(R"([{"text": "x", "offset": 10000000, "duration": 5000000}])", "b"),
               {{"x", 1.0, 1.5}});
}

TEST(TtsTranscript, ElevenLabsCharactersJoinAtWhitespace) {
  expect_words(load_transcript(kDir + "elevenlabs_alignment.json"),
               {{"Hi", 0.0, 0.163}, {"there.", 0.197, 0.662}});
  // normalized_alignment when alignment is absent.
  expect_words(parse_word_json(R"({"normalized_alignment": {"characters": ["o", "k"],
                                  "character_start_times_seconds": [0.5, 0.6],
                                  "character_end_times_seconds": [0.6, 0.8]}})",
                               "c.json"),
               {{"ok", 0.5, 0.8}});
}

TEST(TtsTranscript, GoogleMarksNameTheWordTheyPrecede) {
  expect_words(load_transcript(kDir + "google_timepoints.json"),
               {{"Hello", 0.1, 0.62}, {"world", 0.62, 0.62 + kOpenWordSeconds}});
}

TEST(TtsTranscript, MalformedEventsNameTheFileAndField) {
  EXPECT_EQ(error_of([] {
              parse_word_json(R"([{"time": 0, "type": "word", "value": "a"},
                                  {"time": -5, "type": "word", "value": "b"}])",
                              "a.json");
            }),
            "a.json: mark 1: \"time\" is negative or not finite");
  EXPECT_EQ(error_of([] {
              parse_word_json(R"([{"time": 50, "type": "word", "value": "a"},
                                  {"time": 10, "type": "word", "value": "b"}])",
                              "b.json");
            }),
            "b.json: mark 0: starts after the next word (the marks are out of order)");
  EXPECT_EQ(error_of([] {
              parse_word_json(R"([{"Text": "a", "AudioOffset": 0, "BoundaryType": "Word"}])",
                              "c.json");
            }),
            "c.json: boundary 0: needs a number \"Duration\"");
  EXPECT_EQ(error_of([] {
              parse_word_json(R"({"alignment": {"characters": ["a", "b"],
                                  "character_start_times_seconds": [0],
                                  "character_end_times_seconds": [1, 2]}})",
                              "d.json");
            }),
            "d.json: alignment: needs an array \"character_start_times_seconds\" as long as "
            "\"characters\"");
  EXPECT_EQ(error_of([] {
              parse_word_json(R"({"alignment": {"characters": ["a", 7],
                                  "character_start_times_seconds": [0, 1],
                                  "character_end_times_seconds": [1, 2]}})",
                              "e.json");
            }),
            "e.json: alignment: characters[1]: expected a string");
  EXPECT_EQ(error_of([] {
              parse_word_json(R"({"timepoints": [{"markName": "a", "timeSeconds": "0.5"}]})",
                              "f.json");
            }),
            "f.json: timepoints[0]: needs a number \"timeSeconds\"");
  EXPECT_NE(error_of([] {
              parse_word_json(R"({"timepoints": [{"markName": " ", "timeSeconds": 0.5}]})",
                              "g.json");
            }).find("g.json: timepoints[0]: an empty markName"),
            std::string::npos);
}

TEST(TtsTranscript, JsonLinesNameTheBadLine) {
  EXPECT_EQ(error_of([] {
              parse_word_json("{\"time\": 0, \"type\": \"word\", \"value\": \"a\"}\n\n[1]\n",
                              "a.jsonl");
            }),
            "a.jsonl:3: not a JSON object (JSON Lines: one a line)");
  // Text that is not JSON Lines keeps the JSON parser's own message.
  EXPECT_NE(error_of([] { parse_word_json("[1,\n", "b.jsonl"); }).find("b.jsonl:2: bad JSON"),
            std::string::npos);
}
