#pragma once
// One exception type for every user-facing failure. The CLI prints what() on one line and
// exits non-zero, so a message names the file (and line, or tensor) and what is wrong.
#include <concepts>
#include <stdexcept>
#include <string>

namespace casg {

struct Error : std::runtime_error {
  using std::runtime_error::runtime_error;
};

[[noreturn]] inline void fail(const std::string& message) { throw Error(message); }

// A literal costs nothing until it is needed: no std::string is built when ok holds.
inline void check(bool ok, const char* message) {
  if (!ok) fail(message);
}

inline void check(bool ok, const std::string& message) {
  if (!ok) fail(message);
}

// For checks on hot paths (every dispatch): make_message runs only on failure, so a message
// assembled from shapes and numbers costs nothing when ok holds.
template <std::invocable MakeMessage>
void check(bool ok, MakeMessage&& make_message) {
  if (!ok) fail(make_message());
}

}  // namespace casg
