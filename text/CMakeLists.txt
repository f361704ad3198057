file(GLOB CASG_TEXT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
find_package(ZLIB REQUIRED)
add_library(casg_text STATIC ${CASG_TEXT_SOURCES})
target_include_directories(casg_text PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
# The source tree's data/, for a binary run where it was built (text/bundled_vocab.cpp).
target_compile_definitions(casg_text PRIVATE CASG_SOURCE_DATA="${PROJECT_SOURCE_DIR}/data")
target_link_libraries(casg_text PUBLIC casg_io ZLIB::ZLIB)
