#include "apps/casg/generate_words.hpp"

#include <algorithm>

#include "core/error.hpp"

namespace casg::cli {

std::filesystem::path textgrid_beside(const std::string& out) {
  return std::filesystem::path(out).replace_extension(".TextGrid");
}

std::vector<io::Word> load_timed_words(const std::string& path) {
  std::vector<io::Word> words = io::load_transcript(path);
  check(!words.empty(), "--words " + path + ": no words");
  check(words[0].start != io::kUntimed,
        "--words " + path +
            ": the words have no timings (a .txt has none): give a TextGrid or a timed JSON "
            "(docs/CLI.md, \"Word timings\")");
  return words;
}

std::string words_textgrid(std::vector<io::Word> words, double duration, double slack,
                           const std::string& path) {
  for (size_t i = 0; i < words.size(); ++i) {
    io::Word& w = words[i];
    check(w.end <= duration + slack, [&] {
      return "--words " + path + ": word " + std::to_string(i) + " '" + w.text + "' ends at " +
             std::to_string(w.end) + " s, beyond the audio's " + std::to_string(duration) +
             " s (words and audio from different takes?)";
    });
    w.end = std::min(w.end, duration);
  }
  return io::format_textgrid(words, duration, "--words " + path);
}

}  // namespace casg::cli
