// Word timings: read from a transcript file or from JSON text in memory (every shape
// io::parse_word_json knows: TTS engines' word events, whisper's JSON), and written as a TextGrid.
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "capi/status.hpp"
#include "io/atomic_file.hpp"
#include "io/transcript.hpp"
#include "io/utf8.hpp"

using namespace casg;
using namespace casg::capi;

namespace {

// The words as one block for casg_free_buffer: the casg_word array, then their NUL-terminated
// texts, which the array points into.
casg_word* word_block(const std::vector<io::Word>& words) {
  size_t bytes = words.size() * sizeof(casg_word);
  for (const io::Word& w : words) bytes += w.text.size() + 1;
  auto* block = static_cast<casg_word*>(std::malloc(bytes ? bytes : 1));
  require(block != nullptr, CASG_ERROR_OUT_OF_MEMORY,
          "no memory for " + std::to_string(bytes) + " bytes of words");
  char* text = reinterpret_cast<char*>(block + words.size());
  for (size_t i = 0; i < words.size(); ++i) {
    std::memcpy(text, words[i].text.c_str(), words[i].text.size() + 1);
    block[i] = {text, words[i].start, words[i].end};
    text += words[i].text.size() + 1;
  }
  return block;
}

void give_words(const std::vector<io::Word>& words, casg_word** out, size_t* n_words) {
  *out = word_block(words);
  *n_words = words.size();
}

}  // namespace

extern "C" {

casg_status casg_load_words(const char* path, casg_word** words, size_t* n_words) {
  if (words) *words = nullptr;
  if (n_words) *n_words = 0;
  return guarded([&] {
    require_arg(path, "casg_load_words", "path");
    require_arg(words, "casg_load_words", "words");
    require_arg(n_words, "casg_load_words", "n_words");
    require(std::filesystem::exists(path), CASG_ERROR_NOT_FOUND,
            std::string(path) + ": no such file");
    give_words(as_status(CASG_ERROR_INVALID_ARGUMENT, [&] { return io::load_transcript(path); }),
               words, n_words);
  });
}

casg_status casg_parse_words(const char* json, size_t n_bytes, casg_word** words, size_t* n_words) {
  if (words) *words = nullptr;
  if (n_words) *n_words = 0;
  return guarded([&] {
    require(json != nullptr || n_bytes == 0, CASG_ERROR_INVALID_ARGUMENT,
            "casg_parse_words: json is NULL");
    require_arg(words, "casg_parse_words", "words");
    require_arg(n_words, "casg_parse_words", "n_words");
    const std::string text = n_bytes ? std::string(json, n_bytes) : std::string();
    give_words(as_status(CASG_ERROR_INVALID_ARGUMENT,
                         [&] { return io::parse_word_json(text, "casg_parse_words: json"); }),
               words, n_words);
  });
}

casg_status casg_write_textgrid(const char* path, const casg_word* words, size_t n_words,
                                double duration) {
  return guarded([&] {
    require_arg(path, "casg_write_textgrid", "path");
    require(words != nullptr || n_words == 0, CASG_ERROR_INVALID_ARGUMENT,
            "casg_write_textgrid: words is NULL");
    std::vector<io::Word> ws;
    for (size_t i = 0; i < n_words; ++i) {
      require(words[i].text != nullptr, CASG_ERROR_INVALID_ARGUMENT,
              "casg_write_textgrid: words[" + std::to_string(i) + "].text is NULL");
      ws.push_back({words[i].text, words[i].start, words[i].end});
      as_status(CASG_ERROR_INVALID_ARGUMENT, [&] {
        io::check_utf8(ws.back().text,
                       "casg_write_textgrid: words[" + std::to_string(i) + "].text");
      });
    }
    // Bad words (untimed, out of order, beyond the duration) are the caller's; the file is ours.
    const std::string text = as_status(CASG_ERROR_INVALID_ARGUMENT,
                                       [&] { return io::format_textgrid(ws, duration, path); });
    as_status(CASG_ERROR_IO, [&] { io::write_file_atomic(path, text); });
  });
}

}  // extern "C"
