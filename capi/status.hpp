#pragma once
// The C API's error boundary: every entry point runs its body through guarded(), which turns
// every exception into a casg_status and the calling thread's last error message. No exception
// leaves the library.
//   Failure        thrown by the C API's own checks, with the status it means
//   as_status(s)   a casg::Error from the C++ code inside becomes status s (message unchanged):
//                  the C++ code has one error type, the C API knows which step failed
#include <exception>
#include <string>
#include <utility>

#include "casg/casg.h"
#include "core/error.hpp"

namespace casg::capi {

struct Failure : std::exception {
  Failure(casg_status s, std::string m) : status(s), message(std::move(m)) {}
  const char* what() const noexcept override { return message.c_str(); }
  casg_status status;
  std::string message;
};

[[noreturn]] inline void fail_with(casg_status s, const std::string& message) {
  throw Failure(s, message);
}

inline void require(bool ok, casg_status s, const std::string& message) {
  if (!ok) fail_with(s, message);
}

// "fn: name is NULL" for a required pointer argument.
inline void require_arg(const void* p, const char* fn, const char* name) {
  if (!p) fail_with(CASG_ERROR_INVALID_ARGUMENT, std::string(fn) + ": " + name + " is NULL");
}

void set_last_error(const std::string& message) noexcept;

template <class F>
auto as_status(casg_status s, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const Error& e) {
    throw Failure(s, e.what());
  }
}

template <class F>
casg_status guarded(F&& f) noexcept {
  try {
    f();
    return CASG_OK;
  } catch (const Failure& e) {
    set_last_error(e.message);
    return e.status;
  } catch (const Error& e) {
    set_last_error(e.what());
    return CASG_ERROR_FAILED;
  } catch (const std::bad_alloc&) {
    set_last_error("out of memory");
    return CASG_ERROR_OUT_OF_MEMORY;
  } catch (const std::exception& e) {
    set_last_error(std::string("internal error: ") + e.what());
    return CASG_ERROR_FAILED;
  } catch (...) {
    set_last_error("internal error: an unknown exception");
    return CASG_ERROR_FAILED;
  }
}

}  // namespace casg::capi
