#pragma once
// casg generate --words: each take's timed words (from a TTS engine or an aligner, any format
// io::load_transcript reads), checked against its audio and written beside its output as
// OUT.TextGrid. The generator conditions on audio alone, so the words do not change the motion:
// they make the audio + TextGrid + BVH a take that `casg data prepare --clip` and `casg eval sem`
// read.
#include <filesystem>
#include <string>
#include <vector>

#include "io/transcript.hpp"

namespace casg::cli {

// OUT with its extension replaced: the TextGrid written beside the output OUT.
std::filesystem::path textgrid_beside(const std::string& out);

// The words of `path`; refused when it has no timings (a .txt) or no words.
std::vector<io::Word> load_timed_words(const std::string& path);

// The TextGrid text of `words` (read from `path`) over audio of `duration` seconds. A word may end
// up to `slack` seconds past the audio (TTS engines round; one motion frame) and is cut at its
// end; one ending later, or out of order, is refused naming `path` and the word.
std::string words_textgrid(std::vector<io::Word> words, double duration, double slack,
                           const std::string& path);

}  // namespace casg::cli
