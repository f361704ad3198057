#include "io/tts_words.hpp"

#include <cctype>
#include <cmath>
#include <cstdio>

#include "core/error.hpp"

namespace casg::io {
namespace {

using nlohmann::json;

// The first of `keys` that `e` holds (engines and their SDKs spell one field several ways), or "".
const char* key_of(const json& e, std::initializer_list<const char*> keys) {
  for (const char* k : keys)
    if (e.is_object() && e.contains(k)) return k;
  return "";
}

// The field of `e` under the first of `keys` it holds; an error names the first key.
double number_at(const json& e, std::initializer_list<const char*> keys, const std::string& where) {
  const char* key = key_of(e, keys);
  check(*key && e[key].is_number(), where + ": needs a number \"" + *keys.begin() + "\"");
  const double v = e[key].get<double>();
  check(std::isfinite(v) && v >= 0, where + ": \"" + key + "\" is negative or not finite");
  return v;
}

std::string string_at(const json& e, std::initializer_list<const char*> keys,
                      const std::string& where) {
  const char* key = key_of(e, keys);
  check(*key && e[key].is_string(), where + ": needs a string \"" + *keys.begin() + "\"");
  return e[key].get<std::string>();
}

// A .NET TimeSpan as System.Text.Json writes it, "[d.]hh:mm:ss[.fffffff]": how the C# SDK's
// Duration (a TimeSpan, where AudioOffset is ticks) reaches a JSON file. In ticks.
double timespan_ticks(const std::string& t, const std::string& where) {
  int days = 0, h = 0, m = 0, used = 0;
  double sec = 0;
  const char* c = t.c_str();
  if (std::sscanf(c, "%d.%d:%d:%lf%n", &days, &h, &m, &sec, &used) != 4 ||
      size_t(used) != t.size()) {
    days = 0;
    if (std::sscanf(c, "%d:%d:%lf%n", &h, &m, &sec, &used) != 3 || size_t(used) != t.size())
      used = -1;
  }
  check(used > 0 && days >= 0 && h >= 0 && m >= 0 && sec >= 0 && std::isfinite(sec),
        where + ": \"" + t + "\" is not a duration (ticks, or a TimeSpan \"hh:mm:ss.fffffff\")");
  return (((days * 24.0 + h) * 60 + m) * 60 + sec) * 1e7;
}

bool blank(const std::string& s) {
  for (unsigned char c : s)
    if (!std::isspace(c)) return false;
  return true;
}

// Words that carry their start alone end where the next word starts; the last at `last_end`
// (if after its start) or kOpenWordSeconds after its start. Out-of-order starts fail at the word.
std::vector<Word> close_open_words(std::vector<Word> words, std::vector<std::string> where,
                                   double last_end) {
  for (size_t i = 0; i < words.size(); ++i) {
    const double end = i + 1 < words.size()        ? words[i + 1].start
                       : last_end > words[i].start ? last_end
                                                   : words[i].start + kOpenWordSeconds;
    check(end >= words[i].start, where[i] +
                                     ": starts after the next word (the marks are out of "
                                     "order)");
    words[i].end = end;
  }
  return words;
}

// Amazon Polly's speech marks: {"time": ms, "type": "word", "start": byte, "end": byte, "value":
// "Mary"}; "start"/"end" are offsets in the input text, not times. Sentence marks are skipped;
// "ssml" marks (<mark name="..."/>) are the words when no word marks were asked for.
std::vector<Word> polly_marks(const json& marks, const std::string& name) {
  bool any_word = false;
  for (const json& m : marks)
    any_word = any_word || (m.is_object() && m.contains("type") && m["type"] == "word");
  std::vector<Word> words;
  std::vector<std::string> where;
  double last_viseme = -1;
  for (size_t i = 0; i < marks.size(); ++i) {
    const std::string at = name + ": mark " + std::to_string(i);
    const json& m = marks[i];
    check(m.is_object(), at + ": expected an object {\"time\", \"type\", \"value\"}");
    const std::string type = string_at(m, {"type"}, at);
    const double t = number_at(m, {"time"}, at) / 1000.0;
    if (type == "viseme") last_viseme = std::max(last_viseme, t);
    if (type != (any_word ? "word" : "ssml")) continue;
    const std::string value = string_at(m, {"value"}, at);
    if (blank(value)) continue;
    words.push_back(Word{value, t});
    where.push_back(at);
  }
  return close_open_words(std::move(words), std::move(where), last_viseme);
}

// Azure Speech's word boundary events (SpeechSynthesisWordBoundaryEventArgs: AudioOffset and
// Duration in 100 ns ticks, or Duration as the C# SDK's TimeSpan; Text, BoundaryType) as its
// SDKs name them, and edge-tts's stream
// chunks ({"type": "WordBoundary", "offset", "duration", "text"}, ticks too). Punctuation and
// sentence boundaries are skipped.
std::vector<Word> azure_boundaries(const json& events, const std::string& name) {
  constexpr double kTicksPerSecond = 1e7;
  std::vector<Word> out;
  for (size_t i = 0; i < events.size(); ++i) {
    const std::string at = name + ": boundary " + std::to_string(i);
    const json& e = events[i];
    check(e.is_object(), at + ": expected an object {\"Text\", \"AudioOffset\", \"Duration\"}");
    const char* type_key = key_of(e, {"BoundaryType", "boundaryType", "type"});
    if (*type_key) {
      std::string type = string_at(e, {type_key}, at);
      for (char& c : type) c = char(std::tolower(static_cast<unsigned char>(c)));
      if (type.rfind("word", 0) != 0) continue;  // "Word", "WordBoundary"; not punctuation
    }
    const std::string text = string_at(e, {"Text", "text"}, at);
    // In ticks until the end: offset + duration rounds once, as the engine's own sum would.
    const double offset = number_at(e, {"AudioOffset", "audioOffset", "offset"}, at);
    const char* d = key_of(e, {"Duration", "duration"});
    const double length = *d && e[d].is_string()
                              ? timespan_ticks(e[d].get<std::string>(), at + ": \"" + d + "\"")
                              : number_at(e, {"Duration", "duration"}, at);
    if (!blank(text))
      out.push_back(Word{text, offset / kTicksPerSecond, (offset + length) / kTicksPerSecond});
  }
  return out;
}

// ElevenLabs' with-timestamps responses: {"alignment": {"characters": [...],
// "character_start_times_seconds": [...], "character_end_times_seconds": [...]}} (or
// "normalized_alignment", the text as spoken, when "alignment" is absent). Characters between
// whitespace make a word, from its first character's start to its last one's end.
std::vector<Word> elevenlabs_alignment(const json& doc, const std::string& name) {
  const char* key = key_of(doc, {"alignment", "normalized_alignment"});
  const std::string at = name + ": " + key;
  const json& a = doc[key];
  check(a.is_object(), at + ": expected an object {\"characters\", ...}");
  for (const char* field :
       {"characters", "character_start_times_seconds", "character_end_times_seconds"})
    check(a.contains(field) && a[field].is_array() && a[field].size() == a["characters"].size(),
          at + ": needs an array \"" + field + "\" as long as \"characters\"");
  const json &chars = a["characters"], &starts = a["character_start_times_seconds"],
             &ends = a["character_end_times_seconds"];
  std::vector<Word> out;
  bool open = false;  // the last word goes on while no whitespace came
  for (size_t i = 0; i < chars.size(); ++i) {
    const std::string ci = at + ": characters[" + std::to_string(i) + "]";
    check(chars[i].is_string(), ci + ": expected a string");
    const std::string c = chars[i].get<std::string>();
    if (blank(c)) {
      open = false;
      continue;
    }
    check(starts[i].is_number() && ends[i].is_number(),
          at + ": character_start_times_seconds[" + std::to_string(i) +
              "] and character_end_times_seconds[" + std::to_string(i) + "] must be numbers");
    const double s = starts[i].get<double>(), e = ends[i].get<double>();
    check(std::isfinite(s) && std::isfinite(e) && s >= 0 && e >= s,
          ci + ": bad timing (start " + std::to_string(s) + ", end " + std::to_string(e) + ")");
    if (open) {
      check(s >= out.back().start, ci + ": starts before its word");
      out.back().text += c;
      out.back().end = std::max(out.back().end, e);
    } else {
      out.push_back(Word{c, s, e});
      open = true;
    }
  }
  return out;
}

// Google Cloud Text-to-Speech's SSML marks ({"timepoints": [{"markName", "timeSeconds"}]}, with
// enableTimePointing SSML_MARK). A mark is a moment, not a word: casg reads each mark as naming
// the word it precedes (<mark name="Hello"/>Hello <mark name="world"/>world), which lasts until
// the next mark.
std::vector<Word> google_timepoints(const json& points, const std::string& name) {
  check(points.is_array(), name + ": \"timepoints\" must be an array");
  std::vector<Word> words;
  std::vector<std::string> where;
  for (size_t i = 0; i < points.size(); ++i) {
    const std::string at = name + ": timepoints[" + std::to_string(i) + "]";
    const json& p = points[i];
    check(p.is_object(), at + ": expected an object {\"markName\", \"timeSeconds\"}");
    const std::string mark = string_at(p, {"markName", "mark_name"}, at);
    const double t = number_at(p, {"timeSeconds", "time_seconds"}, at);
    check(!blank(mark), at + ": an empty markName (name each mark after the word it precedes: "
                             "<mark name=\"Hello\"/>Hello)");
    words.push_back(Word{mark, t});
    where.push_back(at);
  }
  return close_open_words(std::move(words), std::move(where), -1);
}

}  // namespace

std::optional<std::vector<Word>> tts_words(const json& j, const std::string& name) {
  if (j.is_object() && *key_of(j, {"alignment", "normalized_alignment"}))
    return elevenlabs_alignment(j, name);
  if (j.is_object() && j.contains("timepoints")) return google_timepoints(j["timepoints"], name);
  const auto is_polly = [](const json& e) { return e.contains("time") && e.contains("type"); };
  const auto is_azure = [](const json& e) {
    return *key_of(e, {"AudioOffset", "audioOffset", "offset"}) != '\0';
  };
  // One event alone: a JSON Lines file of one line is that line's object.
  if (j.is_object() && (is_polly(j) || is_azure(j))) return tts_words(json::array({j}), name);
  if (!j.is_array() || j.empty() || !j[0].is_object()) return std::nullopt;
  if (is_polly(j[0])) return polly_marks(j, name);
  if (is_azure(j[0])) return azure_boundaries(j, name);
  return std::nullopt;
}

std::optional<json> json_lines(const std::string& text, const std::string& name) {
  json out = json::array();
  int line = 0;
  for (size_t i = 0; i < text.size();) {
    const size_t nl = std::min(text.find('\n', i), text.size());
    const std::string s = text.substr(i, nl - i);
    ++line;
    i = nl + 1;
    if (blank(s)) continue;
    json v;
    try {
      v = json::parse(s, nullptr, false);
    } catch (const json::exception& e) {  // a number too large for a double
      fail(name + ":" + std::to_string(line) + ": bad JSON: " + e.what());
    }
    if (out.empty() && (v.is_discarded() || !v.is_object())) return std::nullopt;
    check(!v.is_discarded() && v.is_object(),
          name + ":" + std::to_string(line) + ": not a JSON object (JSON Lines: one a line)");
    out.push_back(std::move(v));
  }
  if (out.empty()) return std::nullopt;
  return out;
}

}  // namespace casg::io
