file(GLOB CASG_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(casg_bench STATIC ${CASG_BENCH_SOURCES})
target_include_directories(casg_bench PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(casg_bench PUBLIC casg_kernels casg_motion nlohmann_json::nlohmann_json)
