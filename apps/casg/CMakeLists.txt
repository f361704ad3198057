file(GLOB CASG_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
# casg --version: the project version and the commit, regenerated at every build.
set(CASG_VERSION_SOURCE ${CMAKE_CURRENT_BINARY_DIR}/version.cpp)
add_custom_target(casg_version
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${CASG_VERSION_SOURCE}
          -DVERSION=${PROJECT_VERSION} -P ${PROJECT_SOURCE_DIR}/cmake/version.cmake
  BYPRODUCTS ${CASG_VERSION_SOURCE}
  COMMENT "casg version")
add_executable(casg ${CASG_CLI_SOURCES} ${CASG_VERSION_SOURCE})
add_dependencies(casg casg_version)
target_link_libraries(casg PRIVATE casg_all casg_tts)
# The binary lands at build/casg, where the README says it is.
set_target_properties(casg PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
