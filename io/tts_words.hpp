#pragma once
// Word timings from the events text-to-speech engines emit beside their audio, for
// parse_word_json (io/transcript.hpp lists the shapes). Each shape is told apart by its fields;
// times become seconds. Engines that give a word's start alone (Polly's speech marks, SSML marks)
// end it where the next word starts, and the last word kOpenWordSeconds after its start (or at
// Polly's last viseme mark, the final silence, when visemes were asked for too).
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "io/transcript.hpp"

namespace casg::io {

// How long the last word of an engine that gives no end times lasts.
inline constexpr double kOpenWordSeconds = 0.3;

// The words of `j` (the file `name`) when it has a TTS engine's shape; nullopt when it has none of
// them. A recognised shape with a bad field fails naming the field ("a.json: mark 3: ...").
std::optional<std::vector<Word>> tts_words(const nlohmann::json& j, const std::string& name);

// Amazon Polly writes its speech marks as JSON Lines, one object a line: `text` as one array of
// them when every non-blank line is a JSON object, nullopt otherwise. `name` is for errors.
std::optional<nlohmann::json> json_lines(const std::string& text, const std::string& name);

}  // namespace casg::io
