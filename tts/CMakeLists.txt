# Speech from text: espeak-ng (libespeak-ng-dev), for `casg say`. Not in casg_all: libcasg and
# the Python module do not synthesise speech, so they do not pull in espeak-ng.
pkg_check_modules(ESPEAK_NG REQUIRED IMPORTED_TARGET espeak-ng)
add_library(casg_tts STATIC espeak.cpp)
target_include_directories(casg_tts PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(casg_tts PUBLIC casg_io PkgConfig::ESPEAK_NG)
