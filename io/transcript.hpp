#pragma once
// Word timings from a transcript, by extension:
//   .TextGrid  Praat TextGrid (long or short text format; BEAT ships the long one). The tier
//              named "words" is read, or the first interval tier if none is; empty intervals
//              (pauses) are dropped.
//   .json      [{"word": "...", "start": s, "end": s}, ...] or {"words": [...]}; seconds. Or
//              whisper's output, told apart by its shape: {"segments": [{"words": [{"word":
//              " hi", "start", "end", ...}]}]} (openai-whisper, faster-whisper; "text" for the
//              word in whisper-timestamped), or whisper.cpp's -ojf {"transcription": [{"tokens":
//              [{"text", "offsets": {"from", "to"}}]}]} (ms; word pieces joined into words).
//              Words lose their leading spaces; errors name the field (segments[2].words[5]).
//              Or a TTS engine's word events (io/tts_words.hpp; times become seconds):
//                Amazon Polly speech marks, a JSON array or JSON Lines (.jsonl) of {"time": ms,
//                  "type": "word", "value"}; sentence and viseme marks skipped, "ssml" marks
//                  taken as the words when there are no word marks
//                Azure Speech / edge-tts word boundaries [{"Text" | "text", "AudioOffset" |
//                  "offset", "Duration" | "duration"}] in 100 ns ticks (a Duration string: a
//                  .NET TimeSpan, "00:00:00.3250000"); a "BoundaryType" /
//                  "type" other than a word's (punctuation, sentence) skipped
//                ElevenLabs {"alignment" | "normalized_alignment": {"characters",
//                  "character_start_times_seconds", "character_end_times_seconds"}}, characters
//                  joined into words at whitespace
//                Google Cloud TTS {"timepoints": [{"markName", "timeSeconds"}]}: each SSML mark
//                  names the word it precedes (<mark name="Hello"/>Hello)
//              Marks give a start alone: a word ends where the next starts, the last one
//              kOpenWordSeconds (0.3 s) later (Polly: at its last viseme mark, if later).
//   .jsonl     JSON Lines (Polly's speech marks file), read as an array of its lines.
//   .txt       plain text, no timings: words split on whitespace, start = end = kUntimed.
// Malformed files fail with the file name and line number.
#include <filesystem>
#include <string>
#include <vector>

namespace casg::io {

inline constexpr double kUntimed = -1.0;

struct Word {
  std::string text;
  double start = kUntimed, end = kUntimed;  // seconds
};

std::vector<Word> load_transcript(const std::filesystem::path& path);

// The same from text already in memory; `name` is used in error messages.
std::vector<Word> parse_textgrid(const std::string& text, const std::string& name);
std::vector<Word> parse_word_json(const std::string& text, const std::string& name);
std::vector<Word> parse_plain_text(const std::string& text);

// A Praat TextGrid (long text format, UTF-8) with one interval tier "words" over [0, duration]:
// the words' intervals and empty ones for the pauses between them, as BEAT ships it and
// parse_textgrid reads it back. Times are written with 17 significant digits, so they round-trip
// exactly. The words must be timed, in order, not overlapping and within [0, duration]; `name`
// (the output) is used in the error.
std::string format_textgrid(const std::vector<Word>& words, double duration,
                            const std::string& name);
void write_textgrid(const std::filesystem::path& path, const std::vector<Word>& words,
                    double duration);

}  // namespace casg::io
