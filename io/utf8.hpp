#pragma once
// The one rule for what is UTF-8 text: the well-formed sequences of RFC 3629 (no overlong forms,
// no surrogates, nothing above U+10FFFF) — the same rule as the JSON writer's, so text that
// passes here can always go into a JSON file casg writes.
#include <cstddef>
#include <string>
#include <string_view>

namespace casg::io {

// The offset of the first byte that does not belong to a well-formed sequence, or npos.
size_t first_invalid_utf8(std::string_view s);

// Fails with "<name>:<line>: not UTF-8 text (byte 0xFF at offset N)" unless `s` is UTF-8.
void check_utf8(std::string_view s, const std::string& name);

}  // namespace casg::io
