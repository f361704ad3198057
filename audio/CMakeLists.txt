file(GLOB CASG_AUDIO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(casg_audio STATIC ${CASG_AUDIO_SOURCES})
target_include_directories(casg_audio PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
# casg_kernels: the Vulkan STFT (mel_gpu.cpp) runs on the GEMM and its own stft kernel.
target_link_libraries(casg_audio PUBLIC casg_io casg_kernels Eigen3::Eigen)
# GCC 12 flags Eigen's AVX-512 intrinsics as maybe-uninitialized (a known false positive).
target_compile_options(casg_audio PUBLIC $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
