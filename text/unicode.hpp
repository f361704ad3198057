#pragma once
// The few Unicode facts the CLIP tokenizer needs, from tables generated out of Python's
// unicodedata (tools/make_unicode_tables.py), so splitting and lower-casing match Python's.
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace casg::text {

bool is_letter(char32_t c);                          // \p{L}
bool is_number(char32_t c);                          // \p{N}
bool is_space(char32_t c);                           // str.isspace()
void append_lower(char32_t c, std::u32string& out);  // str.lower(), which may add 2 code points

std::u32string utf8_decode(std::string_view s);  // throws casg::Error on invalid UTF-8
std::string utf8_encode(std::u32string_view s);
void utf8_append(char32_t c, std::string& out);

}  // namespace casg::text
