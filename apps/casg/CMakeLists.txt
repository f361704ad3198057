file(GLOB CASG_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(casg ${CASG_CLI_SOURCES})
target_link_libraries(casg PRIVATE casg_all)
# The binary lands at build/casg, where the README says it is.
set_target_properties(casg PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
