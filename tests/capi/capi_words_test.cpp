// The C API's word timings: a transcript file or JSON text in memory to one casg_word block, and
// words to a TextGrid that reads back exactly; errors as statuses naming the field.
#include <gtest/gtest.h>

#include "tests/capi/capi_fixture.hpp"

using namespace casg;
using namespace casg::test;

namespace {
const std::string kTranscripts = std::string(CASG_TEST_DATA) + "/transcripts/";
}  // namespace

TEST(CApiWords, LoadsAndParsesTtsEvents) {
  casg_word* w = nullptr;
  size_t n = 0;
  ASSERT_EQ(casg_load_words((kTranscripts + "azure_word_boundaries.json").c_str(), &w, &n), CASG_OK)
      << casg_last_error();
  ASSERT_EQ(n, 2u);  // the punctuation and sentence boundaries are not words
  EXPECT_STREQ(w[0].text, "Hello");
  EXPECT_DOUBLE_EQ(w[0].start, 0.05);
  EXPECT_DOUBLE_EQ(w[1].end, 0.8875);
  casg_free_buffer(w);
  const std::string json = io::read_file(kTranscripts + "google_timepoints.json");
  ASSERT_EQ(casg_parse_words(json.data(), json.size(), &w, &n), CASG_OK) << casg_last_error();
  ASSERT_EQ(n, 2u);
  EXPECT_STREQ(w[1].text, "world");
  EXPECT_DOUBLE_EQ(w[0].end, 0.62);
  casg_free_buffer(w);
  ASSERT_EQ(casg_parse_words("[]", 2, &w, &n), CASG_OK);
  EXPECT_EQ(n, 0u);
  casg_free_buffer(w);
}

TEST(CApiWords, ErrorsAreStatusesNamingTheField) {
  casg_word* w = reinterpret_cast<casg_word*>(1);
  size_t n = 7;
  const std::string missing = kTranscripts + "none.json";
  EXPECT_NE(
      message_of(CASG_ERROR_NOT_FOUND, casg_load_words(missing.c_str(), &w, &n)).find(missing),
      std::string::npos);
  EXPECT_EQ(w, nullptr);
  EXPECT_EQ(n, 0u);
  const std::string bad = R"([{"time": 0, "type": "word"}])";
  EXPECT_EQ(
      message_of(CASG_ERROR_INVALID_ARGUMENT, casg_parse_words(bad.data(), bad.size(), &w, &n)),
      "casg_parse_words: json: mark 0: needs a string \"value\"");
  EXPECT_NE(message_of(CASG_ERROR_INVALID_ARGUMENT, casg_parse_words(nullptr, 3, &w, &n))
                .find("json is NULL"),
            std::string::npos);
  EXPECT_NE(message_of(CASG_ERROR_INVALID_ARGUMENT, casg_load_words(missing.c_str(), nullptr, &n))
                .find("words is NULL"),
            std::string::npos);
}

TEST(CApiWords, TextGridReadsBackExactly) {
  TempDir dir("capi_words");
  const std::string out = (dir.path() / "take.TextGrid").string();
  const casg_word words[] = {{"Hello", 0.1, 1.0 / 3}, {"world", 0.5, 0.9}};
  ASSERT_EQ(casg_write_textgrid(out.c_str(), words, 2, 1.5), CASG_OK) << casg_last_error();
  casg_word* back = nullptr;
  size_t n = 0;
  ASSERT_EQ(casg_load_words(out.c_str(), &back, &n), CASG_OK) << casg_last_error();
  ASSERT_EQ(n, 2u);
  for (size_t i = 0; i < n; ++i) {
    EXPECT_STREQ(back[i].text, words[i].text);
    EXPECT_EQ(back[i].start, words[i].start);
    EXPECT_EQ(back[i].end, words[i].end);
  }
  casg_free_buffer(back);
  const std::string late = (dir.path() / "late.TextGrid").string();
  EXPECT_NE(
      message_of(CASG_ERROR_INVALID_ARGUMENT, casg_write_textgrid(late.c_str(), words, 2, 0.8))
          .find("beyond the audio"),
      std::string::npos);
  const casg_word bytes[] = {{"\xff", 0.1, 0.2}};
  EXPECT_NE(message_of(CASG_ERROR_INVALID_ARGUMENT, casg_write_textgrid(late.c_str(), bytes, 1, 1))
                .find("words[0].text"),
            std::string::npos);
  EXPECT_FALSE(fs::exists(late));
  EXPECT_NE(
      message_of(CASG_ERROR_IO,
                 casg_write_textgrid((dir.path() / "no/dir/x.TextGrid").c_str(), words, 2, 1.5))
          .find("x.TextGrid"),
      std::string::npos);
}
