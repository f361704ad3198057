file(GLOB CASG_EVAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(casg_eval STATIC ${CASG_EVAL_SOURCES})
target_include_directories(casg_eval PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(casg_eval PUBLIC casg_train casg_audio casg_motion casg_kernels casg_io
                      Eigen3::Eigen nlohmann_json::nlohmann_json)
