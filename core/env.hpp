#pragma once
// The one rule for a boolean environment variable (CASG_VALIDATE, CASG_TIMING, ...): unset or
// empty is off, "0" off, "1" on, and anything else an error naming the variable and its value,
// so that CASG_TIMING=0 or a typo never turns a switch on. A number (CASG_THREADS,
// CASG_MAX_INPUT_BYTES) is a whole decimal number inside its range, or an error naming the
// variable: "-1" is never read as "no limit". Named settings (CASG_DEVICE, CASG_GEMM, ...) check
// their names where they are read.
#include <cerrno>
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

// A whole number in [lo, hi]; `fallback` when the variable is unset or empty. Leading blanks,
// trailing text, a fraction or a value outside the range are errors naming the variable.
inline long long env_integer(const char* name, long long lo, long long hi, long long fallback) {
  const std::string v = env_value(name);
  if (v.empty()) return fallback;
  errno = 0;
  char* end = nullptr;
  const long long n = std::strtoll(v.c_str(), &end, 10);
  const bool whole = (v[0] == '-' || (v[0] >= '0' && v[0] <= '9')) && *end == '\0' && errno == 0;
  check(whole && n >= lo && n <= hi, std::string(name) + "=" + v +
                                         ": expected a whole number from " + std::to_string(lo) +
                                         " to " + std::to_string(hi));
  return n;
}

}  // namespace casg
