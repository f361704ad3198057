# Training: backward passes' users (losses, optimizer, root-integration backward), the data
# cache, checkpoints and the two trainers. The per-op backward kernels live in kernels/.
file(GLOB CASG_TRAIN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(casg_train STATIC ${CASG_TRAIN_SOURCES})
target_include_directories(casg_train PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(casg_train PUBLIC casg_kernels casg_motion casg_model casg_io casg_text casg_dist)
