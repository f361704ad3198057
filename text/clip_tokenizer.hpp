#pragma once
// CLIP's byte-level BPE tokenizer, matching openai/CLIP simple_tokenizer.py: clean the text
// (see clean()), split it with CLIP's pattern ('s 't 're 've 'm 'll 'd | letter runs | single
// digits | runs of other symbols), map each piece's UTF-8 bytes to printable characters, run BPE
// with '</w>' marking the end of a word, and frame it as BOS 49406 ... EOS 49407.
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

namespace casg::text {

class ClipTokenizer {
 public:
  // A directory holds vocab.json + merges.txt (Hugging Face); a file is the original
  // bpe_simple_vocab_16e6.txt.gz (gzip or plain text).
  static ClipTokenizer load(const std::filesystem::path& path);
  static ClipTokenizer from_bpe_file(const std::filesystem::path& file);
  static ClipTokenizer from_hf_dir(const std::filesystem::path& dir);

  // BPE ids of the cleaned text, without BOS/EOS, of any length.
  std::vector<int32_t> encode(std::string_view text) const;

  // BOS + encode(text) + EOS, at most `context` ids. Longer text is cut to context - 1 ids and
  // EOS put last (clip.tokenize(truncate=True); the original raises instead). pad fills up to
  // `context` with 0, as clip.tokenize does.
  std::vector<int32_t> tokenize(std::string_view text, size_t context = 77, bool pad = false) const;

  int32_t bos() const { return bos_; }
  int32_t eos() const { return eos_; }
  size_t vocab_size() const { return encoder_.size(); }

  // What CLIP does before splitting: ftfy.fix_text (the parts that matter for ordinary text:
  // curly quotes to straight, Latin ligatures, full-width ASCII, control characters removed),
  // HTML entities unescaped twice (numeric, and amp lt gt quot apos nbsp), whitespace runs
  // collapsed to one space and trimmed, lower case (Python's str.lower()).
  static std::u32string clean(std::string_view text);

 private:
  std::vector<std::string> bpe(const std::string& mapped) const;
  void add_merges(const std::vector<std::pair<std::string, std::string>>& merges);

  std::unordered_map<std::string, int32_t> encoder_;
  std::unordered_map<std::string, int32_t> ranks_;  // "first second" -> merge rank
  std::string byte_char_[256];                      // bytes_to_unicode, UTF-8 encoded
  int32_t bos_ = 49406, eos_ = 49407;
};

}  // namespace casg::text
