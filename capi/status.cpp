// Version, error messages and status names.
#include <cstdlib>
#include <string>

#include "capi/status.hpp"

namespace casg::capi {
namespace {

thread_local std::string g_last_error;

}  // namespace

void set_last_error(const std::string& message) noexcept {
  try {
    g_last_error = message;
  } catch (...) {  // no memory for the message: keep a constant one
    g_last_error.clear();
  }
}

}  // namespace casg::capi

#define CASG_STR2(x) #x
#define CASG_STR(x) CASG_STR2(x)

extern "C" {

const char* casg_version(void) {
  return CASG_STR(CASG_VERSION_MAJOR) "." CASG_STR(CASG_VERSION_MINOR) "." CASG_STR(
      CASG_VERSION_PATCH);
}

const char* casg_last_error(void) { return casg::capi::g_last_error.c_str(); }

const char* casg_status_name(casg_status status) {
  switch (status) {
    case CASG_OK:
      return "CASG_OK";
    case CASG_ERROR_INVALID_ARGUMENT:
      return "CASG_ERROR_INVALID_ARGUMENT";
    case CASG_ERROR_NOT_FOUND:
      return "CASG_ERROR_NOT_FOUND";
    case CASG_ERROR_BAD_MODEL:
      return "CASG_ERROR_BAD_MODEL";
    case CASG_ERROR_BAD_AUDIO:
      return "CASG_ERROR_BAD_AUDIO";
    case CASG_ERROR_BAD_STYLE:
      return "CASG_ERROR_BAD_STYLE";
    case CASG_ERROR_BUFFER_TOO_SMALL:
      return "CASG_ERROR_BUFFER_TOO_SMALL";
    case CASG_ERROR_DEVICE:
      return "CASG_ERROR_DEVICE";
    case CASG_ERROR_UNSUPPORTED:
      return "CASG_ERROR_UNSUPPORTED";
    case CASG_ERROR_STATE:
      return "CASG_ERROR_STATE";
    case CASG_ERROR_OUT_OF_MEMORY:
      return "CASG_ERROR_OUT_OF_MEMORY";
    case CASG_ERROR_IO:
      return "CASG_ERROR_IO";
    case CASG_ERROR_FAILED:
      return "CASG_ERROR_FAILED";
    case CASG_STATUS_MAX_ENUM:
      break;
  }
  return "unknown";
}

void casg_free_buffer(void* buffer) { std::free(buffer); }

}  // extern "C"
