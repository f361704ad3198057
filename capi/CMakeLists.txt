# libcasg: the C API (include/casg/casg.h) over the C++ libraries, which it links privately.
# Static by default; CASG_SHARED=ON builds libcasg.so, which exports only the CASG_API symbols.
file(GLOB CASG_CAPI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)

# The header's version macros are written by hand (a C user reads them); they must be the project's.
file(STRINGS ${PROJECT_SOURCE_DIR}/include/casg/casg.h CASG_H_VERSION REGEX "^#define CASG_VERSION_(MAJOR|MINOR|PATCH) ")
string(REGEX REPLACE "[^0-9;]*([0-9]+)" "\\1" CASG_H_VERSION "${CASG_H_VERSION}")
string(REPLACE ";" "." CASG_H_VERSION "${CASG_H_VERSION}")
if(NOT CASG_H_VERSION STREQUAL PROJECT_VERSION)
  message(FATAL_ERROR "include/casg/casg.h says version ${CASG_H_VERSION}, the project is ${PROJECT_VERSION}")
endif()

if(CASG_SHARED)
  add_library(casg_capi SHARED ${CASG_CAPI_SOURCES})
  # Only CASG_API is exported: the C API's own code is compiled hidden, and the version script
  # makes local what the C++ libraries inside (compiled for the CLI too) and their template
  # instances of libstdc++ would export.
  target_link_options(casg_capi PRIVATE -Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/exports.map
                      -Wl,--no-undefined)
  set_property(TARGET casg_capi APPEND PROPERTY LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/exports.map)
else()
  add_library(casg_capi STATIC ${CASG_CAPI_SOURCES})
endif()
set_target_properties(casg_capi PROPERTIES
  OUTPUT_NAME casg
  CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON
  VERSION ${PROJECT_VERSION}
  # 0.x: a minor release may change the ABI (docs/CAPI.md), so the soname carries it.
  SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
target_include_directories(casg_capi
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>
  PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(casg_capi PRIVATE casg_model casg_motion casg_io casg_kernels casg_runtime)
if(NOT CASG_SHARED)
  # A C program links libcasg.a with the C compiler's driver, which adds neither: after the
  # archives above, so that the linker still needs them when it gets there.
  target_link_libraries(casg_capi INTERFACE stdc++ m)
endif()
