#include "io/utf8.hpp"

#include <algorithm>
#include <cstdio>

#include "core/error.hpp"

namespace casg::io {

size_t first_invalid_utf8(std::string_view s) {
  const auto byte = [&](size_t i) { return static_cast<unsigned char>(s[i]); };
  for (size_t i = 0; i < s.size();) {
    const unsigned char b = byte(i);
    if (b < 0x80) {
      ++i;
      continue;
    }
    // The lead byte sets the length and the range of the second byte (RFC 3629's table), which
    // is what excludes overlong forms, surrogates and code points above U+10FFFF.
    int len = 0;
    unsigned char lo = 0x80, hi = 0xbf;
    if (b >= 0xc2 && b <= 0xdf) {
      len = 2;
    } else if (b >= 0xe0 && b <= 0xef) {
      len = 3;
      if (b == 0xe0) lo = 0xa0;
      if (b == 0xed) hi = 0x9f;
    } else if (b >= 0xf0 && b <= 0xf4) {
      len = 4;
      if (b == 0xf0) lo = 0x90;
      if (b == 0xf4) hi = 0x8f;
    } else {
      return i;
    }
    if (i + 1 >= s.size() || byte(i + 1) < lo || byte(i + 1) > hi) return i;
    for (int k = 2; k < len; ++k)
      if (i + size_t(k) >= s.size() || (byte(i + size_t(k)) & 0xc0) != 0x80) return i;
    i += size_t(len);
  }
  return std::string_view::npos;
}

void check_utf8(std::string_view s, const std::string& name) {
  const size_t at = first_invalid_utf8(s);
  if (at == std::string_view::npos) return;
  const long line = 1 + std::count(s.begin(), s.begin() + long(at), '\n');
  char b[64];
  std::snprintf(b, sizeof b, "byte 0x%02X at offset %zu", static_cast<unsigned char>(s[at]), at);
  fail(name + ":" + std::to_string(line) + ": not UTF-8 text (" + b + "); save it as UTF-8");
}

}  // namespace casg::io
