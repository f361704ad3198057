#include "text/clip_tokenizer.hpp"

#include <zlib.h>

#include <algorithm>
#include <climits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string_view>
#include <utility>

#include "core/error.hpp"
#include "io/atomic_file.hpp"
#include "text/unicode.hpp"

namespace casg::text {
namespace {

// GPT-2/CLIP bytes_to_unicode: printable Latin-1 bytes map to themselves, the other 68 bytes to
// U+0100 onwards, so every byte string becomes printable text without spaces.
bool printable_byte(int b) {
  return (b >= '!' && b <= '~') || (b >= 0xa1 && b <= 0xac) || b >= 0xae;
}

void bytes_to_unicode(std::string (&out)[256]) {
  int n = 0;
  for (int b = 0; b < 256; ++b) {
    std::string s;
    utf8_append(printable_byte(b) ? char32_t(b) : char32_t(256 + n++), s);
    out[b] = s;
  }
}

std::string read_maybe_gzip(const std::filesystem::path& path) {
  const std::string name = path.string();
  check(std::filesystem::is_regular_file(path), name + ": no such file");
  gzFile f = gzopen(name.c_str(), "rb");  // reads plain files transparently too
  check(f != nullptr, name + ": cannot open");
  std::string out;
  char buf[1 << 16];
  int got;
  while ((got = gzread(f, buf, sizeof buf)) > 0) out.append(buf, size_t(got));
  int err = Z_OK;
  const char* msg = gzerror(f, &err);
  const std::string why = msg ? msg : "";
  gzclose(f);
  check(got == 0 && (err == Z_OK || err == Z_STREAM_END), name + ": cannot decompress: " + why);
  return out;
}

std::vector<std::string> split_lines(const std::string& s) {
  std::vector<std::string> lines;
  std::istringstream in(s);
  for (std::string l; std::getline(in, l);) {
    if (!l.empty() && l.back() == '\r') l.pop_back();
    lines.push_back(l);
  }
  return lines;
}

std::pair<std::string, std::string> parse_merge(const std::string& line, const std::string& where,
                                                size_t line_no) {
  const size_t sp = line.find(' ');
  check(sp != std::string::npos && sp > 0 && sp + 1 < line.size() &&
            line.find(' ', sp + 1) == std::string::npos,
        where + ":" + std::to_string(line_no) + ": expected a merge 'first second', got '" + line +
            "'");
  return {line.substr(0, sp), line.substr(sp + 1)};
}

// HTML entities, as html.unescape handles them for ordinary text.
std::u32string unescape_html(const std::u32string& s) {
  static const std::pair<const char32_t*, char32_t> named[] = {{U"amp", U'&'},   {U"lt", U'<'},
                                                               {U"gt", U'>'},    {U"quot", U'"'},
                                                               {U"apos", U'\''}, {U"nbsp", 0xa0}};
  std::u32string out;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] != U'&') {
      out += s[i];
      continue;
    }
    size_t j = i + 1;
    if (j < s.size() && s[j] == U'#') {
      const bool hex = j + 1 < s.size() && (s[j + 1] == U'x' || s[j + 1] == U'X');
      size_t k = j + (hex ? 2 : 1);
      uint64_t v = 0;
      const size_t digits_at = k;
      for (; k < s.size() && k - digits_at < 8; ++k) {
        const char32_t c = s[k];
        int d = c >= U'0' && c <= U'9'          ? int(c - U'0')
                : hex && c >= U'a' && c <= U'f' ? int(c - U'a' + 10)
                : hex && c >= U'A' && c <= U'F' ? int(c - U'A' + 10)
                                                : -1;
        if (d < 0) break;
        v = v * (hex ? 16 : 10) + uint64_t(d);
      }
      if (k > digits_at) {
        out += (v == 0 || v > 0x10ffff || (v >= 0xd800 && v <= 0xdfff)) ? char32_t(0xfffd)
                                                                        : char32_t(v);
        i = (k < s.size() && s[k] == U';') ? k : k - 1;
        continue;
      }
    } else {
      bool done = false;
      for (const auto& [name, ch] : named) {
        const std::u32string_view n(name);
        if (s.compare(j, n.size(), n) == 0 && j + n.size() < s.size() && s[j + n.size()] == U';') {
          out += ch;
          i = j + n.size();
          done = true;
          break;
        }
      }
      if (done) continue;
    }
    out += s[i];
  }
  return out;
}

// fix_latin_ligatures: the ligatures ftfy spells out letter by letter.
constexpr std::pair<char32_t, std::u32string_view> kLigatures[] = {
    {0xfb00, U"ff"},      {0xfb01, U"fi"}, {0xfb02, U"fl"}, {0xfb03, U"ffi"}, {0xfb04, U"ffl"},
    {0xfb05, U"\u017ft"}, {0xfb06, U"st"}, {0x132, U"IJ"},  {0x133, U"ij"}};

const std::u32string_view* ligature_letters(char32_t c) {
  for (const auto& [ligature, letters] : kLigatures)
    if (c == ligature) return &letters;
  return nullptr;
}

// The ftfy.fix_text steps that change ordinary modern text.
std::u32string fix_text(const std::u32string& s) {
  std::u32string out;
  for (char32_t c : s) {
    if (c == 0x2bc || (c >= 0x2018 && c <= 0x201b))
      out += U'\'';  // uncurl_quotes
    else if (c >= 0x201c && c <= 0x201f)
      out += U'"';
    else if (c >= 0xff01 && c <= 0xff5e)
      out += c - 0xff01 + 0x21;  // fix_character_width
    else if (c == 0x3000)
      out += U' ';
    else if (const std::u32string_view* letters = ligature_letters(c))
      out += *letters;
    else if ((c < 0x20 && c != U'\t' && c != U'\n' && c != U'\f' && c != U'\r') || c == 0x7f ||
             c == 0xfeff)
      continue;  // remove_control_chars
    else
      out += c;
  }
  return out;
}

}  // namespace

std::u32string ClipTokenizer::clean(std::string_view text) {
  std::u32string s = unescape_html(unescape_html(fix_text(utf8_decode(text))));
  std::u32string collapsed;
  for (char32_t c : s) {
    if (is_space(c)) {
      if (!collapsed.empty() && collapsed.back() != U' ') collapsed += U' ';
    } else {
      append_lower(c, collapsed);
    }
  }
  if (!collapsed.empty() && collapsed.back() == U' ') collapsed.pop_back();
  return collapsed;
}

void ClipTokenizer::add_merges(const std::vector<std::pair<std::string, std::string>>& merges) {
  for (size_t r = 0; r < merges.size(); ++r)
    ranks_.emplace(merges[r].first + " " + merges[r].second, int32_t(r));
}

ClipTokenizer ClipTokenizer::load(const std::filesystem::path& path) {
  return std::filesystem::is_directory(path) ? from_hf_dir(path) : from_bpe_file(path);
}

ClipTokenizer ClipTokenizer::from_bpe_file(const std::filesystem::path& file) {
  const std::string name = file.string();
  const std::vector<std::string> lines = split_lines(read_maybe_gzip(file));
  // simple_tokenizer.py: skip the version line, keep 49152 - 256 - 2 merges.
  constexpr size_t kMerges = 49152 - 256 - 2;
  check(lines.size() > kMerges, name + ": " + std::to_string(lines.size()) +
                                    " lines, expected at least " + std::to_string(kMerges + 1) +
                                    " (not CLIP's bpe_simple_vocab_16e6?)");
  std::vector<std::pair<std::string, std::string>> merges;
  for (size_t i = 1; i <= kMerges; ++i) merges.push_back(parse_merge(lines[i], name, i + 1));
  ClipTokenizer t;
  bytes_to_unicode(t.byte_char_);
  // Vocabulary order is bytes_to_unicode's insertion order: printable bytes, then the rest.
  std::vector<std::string> order;
  for (int pass = 0; pass < 2; ++pass)
    for (int b = 0; b < 256; ++b)
      if (printable_byte(b) == (pass == 0)) order.push_back(t.byte_char_[b]);
  int32_t id = 0;
  for (const auto& c : order) t.encoder_[c] = id++;
  for (const auto& c : order) t.encoder_[c + "</w>"] = id++;
  for (const auto& [a, b] : merges) t.encoder_.emplace(a + b, id++);
  t.bos_ = t.encoder_["<|startoftext|>"] = id++;
  t.eos_ = t.encoder_["<|endoftext|>"] = id++;
  t.add_merges(merges);
  return t;
}

ClipTokenizer ClipTokenizer::from_hf_dir(const std::filesystem::path& dir) {
  const auto vocab_path = dir / "vocab.json", merges_path = dir / "merges.txt";
  check(
      std::filesystem::is_regular_file(vocab_path) && std::filesystem::is_regular_file(merges_path),
      dir.string() +
          ": expected vocab.json and merges.txt (a Hugging Face CLIP tokenizer directory)");
  ClipTokenizer t;
  bytes_to_unicode(t.byte_char_);
  try {
    const auto vocab = nlohmann::json::parse(io::read_file(vocab_path));
    for (const auto& [tok, id] : vocab.items()) t.encoder_[tok] = id.get<int32_t>();
  } catch (const nlohmann::json::exception& e) {
    fail(vocab_path.string() + ": bad vocabulary JSON: " + e.what());
  }
  const std::vector<std::string> lines = split_lines(io::read_file(merges_path));
  std::vector<std::pair<std::string, std::string>> merges;
  for (size_t i = 0; i < lines.size(); ++i) {
    if (lines[i].empty() || (i == 0 && lines[i].rfind("#version", 0) == 0)) continue;
    merges.push_back(parse_merge(lines[i], merges_path.string(), i + 1));
  }
  t.add_merges(merges);
  for (const char* special : {"<|startoftext|>", "<|endoftext|>"})
    check(t.encoder_.count(special), vocab_path.string() + ": no '" + special + "' token");
  t.bos_ = t.encoder_["<|startoftext|>"];
  t.eos_ = t.encoder_["<|endoftext|>"];
  return t;
}

std::vector<std::string> ClipTokenizer::bpe(const std::string& mapped) const {
  // Symbols are the mapped characters; the last one carries the end-of-word marker.
  std::vector<std::string> word;
  const std::u32string cps = utf8_decode(mapped);
  for (char32_t c : cps) {
    std::string s;
    utf8_append(c, s);
    word.push_back(s);
  }
  word.back() += "</w>";
  while (word.size() > 1) {
    int32_t best = INT32_MAX;
    size_t best_at = 0;
    for (size_t i = 0; i + 1 < word.size(); ++i) {
      const auto it = ranks_.find(word[i] + " " + word[i + 1]);
      if (it != ranks_.end() && it->second < best) best = it->second, best_at = i;
    }
    if (best == INT32_MAX) break;
    const std::string first = word[best_at], second = word[best_at + 1];
    std::vector<std::string> merged;
    for (size_t i = 0; i < word.size();) {
      if (i + 1 < word.size() && word[i] == first && word[i + 1] == second) {
        merged.push_back(first + second);
        i += 2;
      } else {
        merged.push_back(word[i++]);
      }
    }
    word.swap(merged);
  }
  return word;
}

std::vector<int32_t> ClipTokenizer::encode(std::string_view text) const {
  const std::u32string s = clean(text);
  std::vector<int32_t> ids;
  const auto emit = [&](size_t from, size_t to) {
    std::string mapped;
    for (unsigned char b : utf8_encode(s.substr(from, to - from))) mapped += byte_char_[b];
    for (const std::string& sym : bpe(mapped)) {
      const auto it = encoder_.find(sym);
      check(it != encoder_.end(), "CLIP tokenizer: BPE symbol '" + sym + "' not in the vocabulary");
      ids.push_back(it->second);
    }
  };
  static const std::u32string specials[] = {U"<|startoftext|>", U"<|endoftext|>"};
  static const std::u32string contractions[] = {U"'s", U"'t", U"'re", U"'ve", U"'m", U"'ll", U"'d"};
  for (size_t i = 0; i < s.size();) {
    const auto starts = [&](const std::u32string& p) { return s.compare(i, p.size(), p) == 0; };
    bool matched = false;
    for (size_t k = 0; k < 2 && !matched; ++k)
      if (starts(specials[k])) {
        ids.push_back(k == 0 ? bos_ : eos_);
        i += specials[k].size();
        matched = true;
      }
    for (const auto& c : contractions)
      if (!matched && starts(c)) {
        emit(i, i + c.size());
        i += c.size();
        matched = true;
      }
    if (matched) continue;
    size_t j = i;
    if (is_letter(s[i])) {
      while (j < s.size() && is_letter(s[j])) ++j;
    } else if (is_number(s[i])) {
      j = i + 1;
    } else if (!is_space(s[i])) {
      while (j < s.size() && !is_space(s[j]) && !is_letter(s[j]) && !is_number(s[j])) ++j;
    } else {
      ++i;  // whitespace separates pieces
      continue;
    }
    emit(i, j);
    i = j;
  }
  return ids;
}

std::vector<int32_t> ClipTokenizer::tokenize(std::string_view text, size_t context,
                                             bool pad) const {
  check(context >= 2, "CLIP tokenizer: context must hold at least BOS and EOS");
  std::vector<int32_t> ids{bos_};
  const std::vector<int32_t> body = encode(text);
  ids.insert(ids.end(), body.begin(), body.end());
  ids.push_back(eos_);
  if (ids.size() > context) {
    ids.resize(context);
    ids.back() = eos_;
  }
  if (pad) ids.resize(context, 0);
  return ids;
}

}  // namespace casg::text
