file(GLOB CASG_RUNTIME_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(casg_runtime STATIC ${CASG_RUNTIME_SOURCES})
target_include_directories(casg_runtime PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(casg_runtime PUBLIC Vulkan::Vulkan casg_shaders Threads::Threads
                      PRIVATE nlohmann_json::nlohmann_json)
