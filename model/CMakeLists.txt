file(GLOB CASG_MODEL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(casg_model STATIC ${CASG_MODEL_SOURCES})
target_include_directories(casg_model PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(casg_model PUBLIC casg_kernels casg_io casg_audio casg_text casg_motion)
