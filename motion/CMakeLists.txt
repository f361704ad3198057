file(GLOB CASG_MOTION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(casg_motion STATIC ${CASG_MOTION_SOURCES})
target_include_directories(casg_motion PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(casg_motion PUBLIC casg_io glm::glm Eigen3::Eigen nlohmann_json::nlohmann_json)
# Assimp writes the glTF 2 binary of `casg convert --to glb` (motion/gltf.cpp).
find_package(assimp REQUIRED)
target_link_libraries(casg_motion PRIVATE assimp::assimp)
