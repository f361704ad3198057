#pragma once
// Sizes and offsets travel to shaders as 32-bit push constants; a value that does not fit
// must fail loudly rather than wrap into a wrong but plausible index.
#include <cstdint>
#include <string>

#include "core/error.hpp"

namespace casg {

namespace detail {
[[noreturn]] inline void fail_narrow(int64_t v, const char* what) {
  fail(std::string(what) + " = " + std::to_string(v) + " is out of range");
}
}  // namespace detail

// v as a shader's uint; throws casg::Error naming `what` when v is negative or > UINT32_MAX.
inline uint32_t to_u32(int64_t v, const char* what) {
  if (v < 0 || v > int64_t{UINT32_MAX}) detail::fail_narrow(v, what);
  return static_cast<uint32_t>(v);
}

// The same, held to <= INT32_MAX: conv1d's and the STFT's shaders compute positions with
// signed ints; layernorm and ar_feedback keep the 31-bit limit they were written with.
inline uint32_t to_u31(int64_t v, const char* what) {
  if (v < 0 || v > int64_t{INT32_MAX}) detail::fail_narrow(v, what);
  return static_cast<uint32_t>(v);
}

}  // namespace casg
