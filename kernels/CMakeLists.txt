file(GLOB CASG_KERNEL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(casg_kernels STATIC ${CASG_KERNEL_SOURCES})
target_include_directories(casg_kernels PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
# No OpenMP: the CPU backend threads its own loops (parallel.hpp), so Eigen stays on one thread.
# casg_io: the tuner's cache file (kernels/tuner.hpp) is written whole and read with its limits.
target_link_libraries(casg_kernels PUBLIC casg_runtime casg_io Eigen3::Eigen Threads::Threads)
