# Training building blocks: losses, optimizer (Adam/AdamW, LR decay, global-norm clipping),
# root-integration backward. The per-op backward kernels live in kernels/ beside their forwards.
file(GLOB CASG_TRAIN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(casg_train STATIC ${CASG_TRAIN_SOURCES})
target_include_directories(casg_train PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(casg_train PUBLIC casg_kernels casg_motion)
