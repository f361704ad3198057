file(GLOB CASG_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
pkg_check_modules(EBUR128 REQUIRED IMPORTED_TARGET libebur128)
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)
add_library(casg_io STATIC ${CASG_IO_SOURCES})
target_include_directories(casg_io PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(casg_io PUBLIC nlohmann_json::nlohmann_json PkgConfig::SNDFILE PkgConfig::SOXR
                      PkgConfig::EBUR128 PkgConfig::LIBZIP)
