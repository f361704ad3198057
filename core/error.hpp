#pragma once
// One exception type for every user-facing failure. The CLI prints what() on one line and
// exits non-zero, so a message names the file (and line, or tensor) and what is wrong.
#include <stdexcept>
#include <string>

namespace casg {

struct Error : std::runtime_error {
  using std::runtime_error::runtime_error;
};

[[noreturn]] inline void fail(const std::string& message) { throw Error(message); }

inline void check(bool ok, const std::string& message) {
  if (!ok) fail(message);
}

}  // namespace casg
