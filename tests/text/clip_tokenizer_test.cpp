// CLIP BPE tokenizer vs. ids from tools/clip_tokenizer_reference.py (openai/CLIP's algorithm in
// Python with the regex module), from the original vocabulary and from an HF-style directory.
#include <gtest/gtest.h>
#include <unistd.h>
#include <zlib.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "core/error.hpp"
#include "io/atomic_file.hpp"
#include "text/clip_tokenizer.hpp"
#include "text/unicode.hpp"

using casg::text::ClipTokenizer;

namespace {

const std::string kVocab = std::string(CASG_SOURCE_DIR) + "/data/clip/bpe_simple_vocab_16e6.txt.gz";

const ClipTokenizer& original() {
  static const ClipTokenizer t = ClipTokenizer::load(kVocab);
  return t;
}

nlohmann::json cases() {
  return nlohmann::json::parse(
      casg::io::read_file(std::string(CASG_TEST_DATA) + "/text/clip_cases.json"));
}

}  // namespace

TEST(ClipTokenizer, MatchesReferenceIds) {
  const ClipTokenizer& t = original();
  EXPECT_EQ(t.vocab_size(), 49408u);
  EXPECT_EQ(t.bos(), 49406);
  EXPECT_EQ(t.eos(), 49407);
  for (const auto& c : cases()) {
    const std::string text = c["text"];
    EXPECT_EQ(t.encode(text), c["encoded"].get<std::vector<int32_t>>()) << text;
    EXPECT_EQ(t.tokenize(text), c["tokens"].get<std::vector<int32_t>>()) << text;
  }
}

TEST(ClipTokenizer, LongTextIsTruncatedWithEosLast) {
  const auto all = cases();
  const std::string text = all.back()["text"];
  const auto ids = original().tokenize(text);
  ASSERT_EQ(ids.size(), 77u);
  EXPECT_EQ(ids.front(), 49406);
  EXPECT_EQ(ids.back(), 49407);
  const auto padded = original().tokenize("a photo of a cat", 77, true);
  ASSERT_EQ(padded.size(), 77u);
  EXPECT_EQ(padded[6], 49407);
  EXPECT_EQ(padded[7], 0);
}

TEST(ClipTokenizer, CleaningRules) {
  EXPECT_EQ(casg::text::utf8_encode(ClipTokenizer::clean("  Don’t\t\tSHOUT &amp;amp; ＯＫ\n ")),
            "don't shout & ok");
  EXPECT_EQ(original().encode("Hello"), original().encode("  hello  "));
  EXPECT_THROW(original().encode("bad \xff utf8"), casg::Error);
}

TEST(ClipTokenizer, HuggingFaceDirectoryGivesSameIds) {
  // Build vocab.json + merges.txt the way HF's CLIPTokenizer files are laid out.
  std::string gz;
  {
    gzFile f = gzopen(kVocab.c_str(), "rb");
    ASSERT_NE(f, nullptr);
    char buf[1 << 16];
    for (int n; (n = gzread(f, buf, sizeof buf)) > 0;) gz.append(buf, size_t(n));
    gzclose(f);
  }
  std::vector<std::string> lines;
  for (size_t a = 0, b; (b = gz.find('\n', a)) != std::string::npos; a = b + 1)
    lines.push_back(gz.substr(a, b - a));
  const size_t n_merges = 49152 - 256 - 2;
  const auto dir =
      std::filesystem::temp_directory_path() / ("casg_hf_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::string merges = "#version: 0.2\n";
  nlohmann::json vocab;
  std::vector<std::string> byte_chars;
  // simple_tokenizer's order: printable bytes as themselves, then the rest from U+0100.
  for (int pass = 0, n = 0; pass < 2; ++pass)
    for (int b = 0; b < 256; ++b) {
      const bool printable = (b >= '!' && b <= '~') || (b >= 0xa1 && b <= 0xac) || b >= 0xae;
      if (printable != (pass == 0)) continue;
      std::string s;
      casg::text::utf8_append(printable ? char32_t(b) : char32_t(256 + n++), s);
      byte_chars.push_back(s);
    }
  int id = 0;
  for (const auto& c : byte_chars) vocab[c] = id++;
  for (const auto& c : byte_chars) vocab[c + "</w>"] = id++;
  for (size_t i = 1; i <= n_merges; ++i) {
    merges += lines[i] + "\n";
    const std::string& l = lines[i];
    const size_t sp = l.find(' ');
    vocab[l.substr(0, sp) + l.substr(sp + 1)] = id++;
  }
  vocab["<|startoftext|>"] = id++;
  vocab["<|endoftext|>"] = id++;
  casg::io::write_file_atomic(dir / "vocab.json", vocab.dump());
  casg::io::write_file_atomic(dir / "merges.txt", merges);
  const ClipTokenizer hf = ClipTokenizer::load(dir);
  for (const auto& c : cases())
    EXPECT_EQ(hf.tokenize(c["text"].get<std::string>()), c["tokens"].get<std::vector<int32_t>>());
  std::filesystem::remove_all(dir);
  EXPECT_THROW(ClipTokenizer::load(dir), casg::Error);
}
