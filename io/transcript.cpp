#include "io/transcript.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <nlohmann/json.hpp>

#include "core/error.hpp"
#include "io/atomic_file.hpp"
#include "io/tts_words.hpp"
#include "io/utf8.hpp"

namespace casg::io {
namespace {

// Praat's text formats are one stream of values (numbers, "strings", <flags>); the long format
// adds labels ("xmin =", "intervals [3]:") that carry no data. Dropping the labels leaves the
// short format's sequence, so one reader handles both.
struct Token {
  enum Kind { Number, String, Flag } kind;
  std::string text;
  double number = 0;
  int line = 0;
};

std::vector<Token> lex_praat(const std::string& s, const std::string& name) {
  std::vector<Token> out;
  int line = 1;
  for (size_t i = 0; i < s.size();) {
    const char c = s[i];
    if (c == '\n') {
      ++line;
      ++i;
      continue;
    }
    if (std::isspace(static_cast<unsigned char>(c))) {
      ++i;
      continue;
    }
    if (c == '!') {  // comment to end of line
      while (i < s.size() && s[i] != '\n') ++i;
      continue;
    }
    if (c == '"') {
      Token t{Token::String, "", 0, line};
      for (++i;; ++i) {
        check(i < s.size(), name + ":" + std::to_string(t.line) + ": unterminated string");
        if (s[i] == '"') {
          if (i + 1 < s.size() && s[i + 1] == '"') {
            t.text += '"';
            ++i;
            continue;
          }
          ++i;
          break;
        }
        if (s[i] == '\n') ++line;
        t.text += s[i];
      }
      out.push_back(std::move(t));
      continue;
    }
    size_t j = i;
    while (j < s.size() && !std::isspace(static_cast<unsigned char>(s[j]))) ++j;
    const std::string word = s.substr(i, j - i);
    if (c == '<') {
      out.push_back({Token::Flag, word, 0, line});
    } else if (std::isdigit(static_cast<unsigned char>(c)) || c == '-' || c == '+' || c == '.') {
      size_t used = 0;
      double v = 0;
      try {
        v = std::stod(word, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      check(used == word.size(), name + ":" + std::to_string(line) + ": bad number '" + word + "'");
      out.push_back({Token::Number, word, v, line});
    } else {
      // The long format's labels; anything else is a stray word where a value belongs.
      static const char* labels[] = {
          "File", "type",       "=",         "Object",  "class",  "xmin", "xmax", "tiers?", "size",
          "item", "intervals:", "intervals", "points:", "points", "name", "text", "number", "mark"};
      const bool bracket = word.front() == '[';
      check(bracket || std::find(std::begin(labels), std::end(labels), word) != std::end(labels),
            name + ":" + std::to_string(line) + ": unexpected '" + word + "'");
    }
    i = j;
  }
  return out;
}

class TokenStream {
 public:
  TokenStream(std::vector<Token> t, std::string name) : t_(std::move(t)), name_(std::move(name)) {}
  const Token& next(Token::Kind kind, const char* what) {
    if (i_ >= t_.size())
      fail(name_ + ":" + std::to_string(t_.empty() ? 1 : t_.back().line) +
           ": file ends early, expected " + what);
    const Token& t = t_[i_++];
    if (t.kind != kind)
      fail(name_ + ":" + std::to_string(t.line) + ": expected " + what + ", found '" + t.text +
           "'");
    return t;
  }
  double number(const char* what) { return next(Token::Number, what).number; }
  int64_t count(const char* what) {
    const Token& t = next(Token::Number, what);
    if (t.number < 0 || t.number != std::floor(t.number))
      fail(name_ + ":" + std::to_string(t.line) + ": expected a count for " + what);
    return int64_t(t.number);
  }
  int line() const { return i_ ? t_[i_ - 1].line : 1; }

 private:
  std::vector<Token> t_;
  size_t i_ = 0;
  std::string name_;
};

int line_of(const std::string& text, size_t byte) {
  return 1 + int(std::count(text.begin(), text.begin() + long(std::min(byte, text.size())), '\n'));
}

}  // namespace

std::vector<Word> parse_textgrid(const std::string& text, const std::string& name) {
  check(text.size() < 2 ||
            !((text[0] == '\xff' && text[1] == '\xfe') || (text[0] == '\xfe' && text[1] == '\xff')),
        name + ": UTF-16 TextGrid; save it as UTF-8 (Praat: Save as text file, UTF-8)");
  check_utf8(text, name);
  TokenStream ts(lex_praat(text, name), name);
  const Token& type = ts.next(Token::String, "\"ooTextFile\"");
  check(type.text == "ooTextFile",
        name + ":" + std::to_string(type.line) + ": not a Praat text file");
  const Token& cls = ts.next(Token::String, "\"TextGrid\"");
  check(cls.text == "TextGrid", name + ":" + std::to_string(cls.line) + ": object class is '" +
                                    cls.text + "', not TextGrid");
  ts.number("xmin");
  ts.number("xmax");
  const Token& tiers = ts.next(Token::Flag, "<exists>");
  if (tiers.text != "<exists>") return {};
  const int64_t n_tiers = ts.count("the number of tiers");
  std::vector<Word> chosen;
  bool have = false, have_words = false;
  for (int64_t k = 0; k < n_tiers; ++k) {
    const std::string tier_class = ts.next(Token::String, "a tier class").text;
    const std::string tier_name = ts.next(Token::String, "a tier name").text;
    ts.number("tier xmin");
    ts.number("tier xmax");
    const int64_t n = ts.count("the number of intervals");
    std::vector<Word> words;
    if (tier_class == "IntervalTier") {
      for (int64_t i = 0; i < n; ++i) {
        Word w;
        w.start = ts.number("interval xmin");
        w.end = ts.number("interval xmax");
        w.text = ts.next(Token::String, "interval text").text;
        if (w.end < w.start)
          fail(name + ":" + std::to_string(ts.line()) + ": interval ends before it starts");
        if (w.text.find_first_not_of(" \t") != std::string::npos) words.push_back(std::move(w));
      }
      const bool is_words = tier_name == "words";
      if (!have || (is_words && !have_words)) {
        chosen = std::move(words);
        have = true;
        have_words = is_words;
      }
    } else if (tier_class == "TextTier") {
      for (int64_t i = 0; i < n; ++i) {
        ts.number("point time");
        ts.next(Token::String, "point text");
      }
    } else {
      fail(name + ":" + std::to_string(ts.line()) + ": unknown tier class '" + tier_class + "'");
    }
  }
  check(have, name + ": no interval tier");
  return chosen;
}

namespace {

// A word's text without the spaces whisper's tokens carry (" hello"); "" for a space alone.
std::string trimmed(const std::string& t) {
  const size_t b = t.find_first_not_of(" \t\r\n"), e = t.find_last_not_of(" \t\r\n");
  return b == std::string::npos ? std::string() : t.substr(b, e - b + 1);
}

double timing(const nlohmann::json& e, const char* key, const std::string& where) {
  check(e.contains(key) && e[key].is_number(), where + ": needs a number \"" + key + "\"");
  return e[key].get<double>();
}

void check_timing(const Word& w, const std::string& where) {
  check(std::isfinite(w.start) && std::isfinite(w.end) && w.start >= 0 && w.end >= w.start,
        where + ": bad timing (start " + std::to_string(w.start) + ", end " +
            std::to_string(w.end) + ")");
}

// {"word" | "text": "...", "start": s, "end": s}: casg's own lists, openai-whisper and
// faster-whisper ("word"), whisper-timestamped ("text"). Spaces-only words are dropped.
void add_timed_word(const nlohmann::json& e, const std::string& where, std::vector<Word>& out) {
  const char* key = e.is_object() && e.contains("word") ? "word" : "text";
  check(e.is_object() && e.contains(key) && e[key].is_string(),
        where + ": needs a string \"word\"");
  Word w{trimmed(e[key].get<std::string>()), timing(e, "start", where), timing(e, "end", where)};
  check_timing(w, where);
  if (!w.text.empty()) out.push_back(std::move(w));
}

// fn(segment, where) for each segment of the whisper JSON `name`, the array under `key`; `where`
// names the segment in errors ("a.json: segments[2]").
template <class Fn>
void for_each_segment(const nlohmann::json& segments, const std::string& name, const char* key,
                      Fn&& fn) {
  check(segments.is_array(), name + ": \"" + key + "\" must be an array");
  for (size_t i = 0; i < segments.size(); ++i)
    fn(segments[i], name + ": " + key + "[" + std::to_string(i) + "]");
}

// openai-whisper / faster-whisper / whisper-timestamped: {"segments": [{"words": [...]}]}.
std::vector<Word> whisper_segments(const nlohmann::json& segments, const std::string& name) {
  std::vector<Word> out;
  for_each_segment(segments, name, "segments", [&](const auto& seg, const std::string& where) {
    check(seg.is_object(), where + ": expected an object");
    // Segment times alone would put every word of a sentence at one moment.
    check(
        seg.contains("words") && seg["words"].is_array(),
        where + ": no \"words\" array (run whisper with word timestamps: --word_timestamps True)");
    const auto& words = seg["words"];
    for (size_t k = 0; k < words.size(); ++k)
      add_timed_word(words[k], where + ".words[" + std::to_string(k) + "]", out);
  });
  return out;
}

// whisper.cpp's full JSON (-ojf): {"transcription": [{"tokens": [{"text", "offsets": {"from",
// "to"}}]}]}, offsets in ms. Tokens are word pieces: one that starts with a space starts a word,
// the others extend it; special tokens ("[_BEG_]", "[_TT_150]") are skipped.
std::vector<Word> whisper_cpp_tokens(const nlohmann::json& transcription, const std::string& name) {
  std::vector<Word> out;
  for_each_segment(transcription, name, "transcription", [&](const auto& seg, const auto& where) {
    check(seg.is_object() && seg.contains("tokens") && seg["tokens"].is_array(),
          where + ": no \"tokens\" array (whisper.cpp writes it with -ojf, --output-json-full)");
    bool open = false;  // a word may continue from the previous token
    for (size_t k = 0; k < seg["tokens"].size(); ++k) {
      const std::string at = where + ".tokens[" + std::to_string(k) + "]";
      const nlohmann::json& t = seg["tokens"][k];
      check(t.is_object() && t.contains("text") && t["text"].is_string(),
            at + ": needs a string \"text\"");
      const std::string text = t["text"].get<std::string>();
      if (text.size() >= 4 && text.rfind("[_", 0) == 0 && text.back() == ']') continue;
      check(t.contains("offsets") && t["offsets"].is_object(),
            at + ": needs \"offsets\" {\"from\", \"to\"}");
      const double from = timing(t["offsets"], "from", at + ".offsets") / 1000.0,
                   to = timing(t["offsets"], "to", at + ".offsets") / 1000.0;
      const std::string piece = trimmed(text);
      if (piece.empty()) {
        open = false;
        continue;
      }
      if (open && text[0] != ' ') {
        out.back().text += piece;
        out.back().end = to;
      } else {
        out.push_back(Word{piece, from, to});
        open = true;
      }
      check_timing(out.back(), at);
    }
  });
  return out;
}

}  // namespace

std::vector<Word> parse_word_json(const std::string& text, const std::string& name) {
  check_utf8(text, name);  // before the parser, whose message would quote the bad bytes
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    std::optional<nlohmann::json> lines = json_lines(text, name);
    if (!lines)
      fail(name + ":" + std::to_string(line_of(text, e.byte ? e.byte - 1 : 0)) +
           ": bad JSON: " + e.what());
    j = std::move(*lines);
  } catch (const nlohmann::json::exception& e) {  // e.g. a number too large for a double
    fail(name + ": bad JSON: " + e.what());
  }
  if (std::optional<std::vector<Word>> tts = tts_words(j, name)) return std::move(*tts);
  if (j.is_object() && j.contains("segments")) return whisper_segments(j["segments"], name);
  if (j.is_object() && j.contains("transcription"))
    return whisper_cpp_tokens(j["transcription"], name);
  if (j.is_object() && j.contains("words")) j = j["words"];
  check(j.is_array(), name +
                          ": expected an array of {\"word\", \"start\", \"end\"}, whisper's "
                          "{\"segments\": [...]}, whisper.cpp's {\"transcription\": [...]} or a "
                          "TTS engine's word events (docs/CLI.md, \"Word timings\")");
  std::vector<Word> out;
  for (size_t i = 0; i < j.size(); ++i)
    add_timed_word(j[i], name + ": word " + std::to_string(i), out);
  return out;
}

std::vector<Word> parse_plain_text(const std::string& text) {
  std::vector<Word> out;
  size_t i = 0;
  while (i < text.size()) {
    while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
    size_t j = i;
    while (j < text.size() && !std::isspace(static_cast<unsigned char>(text[j]))) ++j;
    if (j > i) out.push_back(Word{text.substr(i, j - i)});
    i = j;
  }
  return out;
}

std::vector<Word> load_transcript(const std::filesystem::path& path) {
  const std::string name = path.string();
  check(std::filesystem::is_regular_file(path), name + ": no such file");
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return char(std::tolower(c)); });
  const std::string text = read_file(path);
  if (ext == ".textgrid") return parse_textgrid(text, name);
  if (ext == ".json" || ext == ".jsonl") return parse_word_json(text, name);
  if (ext == ".txt") {
    check_utf8(text, name);
    return parse_plain_text(text);
  }
  fail(name + ": unknown transcript type '" + ext +
       "' (expected .TextGrid, .json, .jsonl or .txt)");
}

}  // namespace casg::io
