#pragma once
// A JSON value of exactly the type a reader needs. nlohmann's get<int>() truncates 256.9, wraps
// 2^40 + 256, and converts a float such as 1e90 to an integer with undefined behaviour; every
// reader of casg's own files (model config, cache index, checkpoint state, safetensors headers)
// goes through this instead. `what` opens the error message (a file and key).
#include <cmath>
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <type_traits>

#include "core/error.hpp"

namespace casg::io {

template <class T>
T json_as(const nlohmann::json& v, const std::string& what) {
  if constexpr (std::is_same_v<T, bool>) {
    check(v.is_boolean(), what + " must be true or false, got " + v.dump());
  } else if constexpr (std::is_integral_v<T>) {
    check(v.is_number_integer(), what + " must be an integer, got " + v.dump());
    constexpr uint64_t max = uint64_t(std::numeric_limits<T>::max());
    bool fits;
    if (v.is_number_unsigned()) {
      fits = v.get<uint64_t>() <= max;
    } else {
      const int64_t x = v.get<int64_t>();
      fits = x >= 0 ? uint64_t(x) <= max
                    : std::is_signed_v<T> && x >= int64_t(std::numeric_limits<T>::min());
    }
    check(fits, what + " = " + v.dump() + " is out of range");
  } else if constexpr (std::is_floating_point_v<T>) {
    check(v.is_number() && std::isfinite(v.get<double>()),
          what + " must be a finite number, got " + v.dump());
  } else {
    check(v.is_string(), what + " must be a string, got " + v.dump());
  }
  return v.get<T>();
}

}  // namespace casg::io
