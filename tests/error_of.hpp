#pragma once
// The one way the tests read a refusal's message: every casg failure is a casg::Error whose
// what() is the one line the user sees.
#include <string>
#include <utility>

#include "core/error.hpp"

namespace casg::test {

// The message of the casg::Error `f` throws, "(no error)" when it throws none (so that a test
// expecting a message fails showing that nothing was refused).
template <typename F>
std::string error_of(F&& f) {
  try {
    std::forward<F>(f)();
  } catch (const casg::Error& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace casg::test
