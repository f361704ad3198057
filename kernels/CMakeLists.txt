find_package(OpenMP REQUIRED)
file(GLOB CASG_KERNEL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(casg_kernels STATIC ${CASG_KERNEL_SOURCES})
target_include_directories(casg_kernels PUBLIC ${PROJECT_SOURCE_DIR})
# OpenMP lets Eigen's GEMM use both cores: the CPU reference is also a benchmark baseline.
target_link_libraries(casg_kernels PUBLIC casg_runtime Eigen3::Eigen OpenMP::OpenMP_CXX)
