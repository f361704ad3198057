#include "text/unicode.hpp"

#include <algorithm>

#include "core/error.hpp"
#include "io/utf8.hpp"

namespace casg::text {
namespace {
struct CodeRange {
  char32_t lo, hi;
};
struct LowerPair {
  char32_t from, to;
};
struct LowerMulti {
  char32_t from, a, b;
};
#include "text/unicode_tables.inc"

template <size_t N>
bool in(const CodeRange (&table)[N], char32_t c) {
  const auto it = std::upper_bound(std::begin(table), std::end(table), c,
                                   [](char32_t v, const CodeRange& r) { return v < r.lo; });
  return it != std::begin(table) && c <= std::prev(it)->hi;
}
}  // namespace

bool is_letter(char32_t c) { return in(kLetters, c); }
bool is_number(char32_t c) { return in(kNumbers, c); }
bool is_space(char32_t c) { return in(kSpaces, c); }

void append_lower(char32_t c, std::u32string& out) {
  for (const auto& m : kLowerMulti)
    if (m.from == c) {
      out += m.a;
      out += m.b;
      return;
    }
  const auto it = std::lower_bound(std::begin(kLower), std::end(kLower), c,
                                   [](const LowerPair& p, char32_t v) { return p.from < v; });
  out += (it != std::end(kLower) && it->from == c) ? it->to : c;
}

std::u32string utf8_decode(std::string_view s) {
  const size_t bad = io::first_invalid_utf8(s);
  check(bad == std::string_view::npos,
        "text is not valid UTF-8 (byte " + std::to_string(bad) + ")");
  std::u32string out;
  for (size_t i = 0; i < s.size();) {  // well-formed: the lead byte gives the length
    const unsigned char b = static_cast<unsigned char>(s[i]);
    const int len = b < 0x80 ? 1 : b < 0xe0 ? 2 : b < 0xf0 ? 3 : 4;
    char32_t c = len == 1 ? b : b & (0xff >> (len + 1));
    for (int k = 1; k < len; ++k) c = c << 6 | (static_cast<unsigned char>(s[i + k]) & 0x3f);
    out += c;
    i += size_t(len);
  }
  return out;
}

void utf8_append(char32_t c, std::string& out) {
  if (c < 0x80) {
    out += char(c);
  } else if (c < 0x800) {
    out += char(0xc0 | c >> 6), out += char(0x80 | (c & 0x3f));
  } else if (c < 0x10000) {
    out += char(0xe0 | c >> 12), out += char(0x80 | (c >> 6 & 0x3f)),
        out += char(0x80 | (c & 0x3f));
  } else {
    out += char(0xf0 | c >> 18), out += char(0x80 | (c >> 12 & 0x3f));
    out += char(0x80 | (c >> 6 & 0x3f)), out += char(0x80 | (c & 0x3f));
  }
}

std::string utf8_encode(std::u32string_view s) {
  std::string out;
  for (char32_t c : s) utf8_append(c, out);
  return out;
}

}  // namespace casg::text
