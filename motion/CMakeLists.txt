file(GLOB CASG_MOTION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(casg_motion STATIC ${CASG_MOTION_SOURCES})
target_include_directories(casg_motion PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(casg_motion PUBLIC casg_io glm::glm Eigen3::Eigen nlohmann_json::nlohmann_json)
