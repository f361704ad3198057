# The C example against an installed casg: cmake -S examples -B build-example -DCMAKE_PREFIX_PATH=PREFIX
cmake_minimum_required(VERSION 3.20)
project(casg_example C)
find_package(casg 0.2 REQUIRED)
add_executable(generate generate.c)
set_target_properties(generate PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_link_libraries(generate PRIVATE casg::casg)
