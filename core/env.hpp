#pragma once
// The one rule for a boolean environment variable (CASG_VALIDATE, CASG_TIMING, ...): unset or
// empty is off, "0" off, "1" on, and anything else an error naming the variable and its value,
// so that CASG_TIMING=0 or a typo never turns a switch on. Numeric and named settings
// (CASG_THREADS, CASG_DEVICE, ...) keep their own parsing.
#include <cstdlib>
#include <string>

#include "core/error.hpp"

namespace casg {

// The variable's value, "" when it is unset.
inline std::string env_value(const char* name) {
  const char* v = std::getenv(name);
  return v ? v : "";
}

inline bool env_flag(const char* name) {
  const std::string v = env_value(name);
  if (v.empty() || v == "0") return false;
  if (v == "1") return true;
  fail(std::string(name) + "=" + v + ": expected 0 or 1");
}

}  // namespace casg
