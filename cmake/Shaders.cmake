# casg_add_shader(NAME <kernel name> SOURCE <file.comp> [DEFINES A=1 B ...])
# Compiles one variant of a compute shader to SPIR-V at build time. glslangValidator writes a
# depfile so editing an included .glsl rebuilds every user. The variants are collected in the
# global property CASG_SHADERS and embedded into the binary by casg_embed_shaders().
find_program(GLSLANG_VALIDATOR glslangValidator REQUIRED)

function(casg_add_shader)
  cmake_parse_arguments(S "" "NAME;SOURCE" "DEFINES" ${ARGN})
  set(src ${CMAKE_CURRENT_SOURCE_DIR}/${S_SOURCE})
  set(spv ${CMAKE_CURRENT_BINARY_DIR}/spv/${S_NAME}.spv)
  set(defs "")
  foreach(d ${S_DEFINES})
    list(APPEND defs "-D${d}")
  endforeach()
  add_custom_command(
    OUTPUT ${spv}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/spv
    COMMAND ${GLSLANG_VALIDATOR} -V --target-env vulkan1.1 -S comp ${defs}
            -I${CMAKE_CURRENT_SOURCE_DIR} --depfile ${spv}.d -o ${spv} ${src}
    DEPENDS ${src}
    DEPFILE ${spv}.d
    COMMENT "glslang ${S_NAME}"
    VERBATIM)
  set_property(GLOBAL APPEND PROPERTY CASG_SHADERS "${S_NAME}|${spv}")
endfunction()

# Writes one C++ file holding every SPIR-V blob and a name -> words table, builds casg_shaders.
function(casg_embed_shaders)
  get_property(shaders GLOBAL PROPERTY CASG_SHADERS)
  set(manifest "")
  set(spvs "")
  foreach(entry ${shaders})
    string(REPLACE "|" ";" parts "${entry}")
    list(GET parts 1 spv)
    list(APPEND spvs ${spv})
    string(APPEND manifest "${entry}\n")
  endforeach()
  set(list_file ${CMAKE_CURRENT_BINARY_DIR}/shaders.manifest)
  file(WRITE ${list_file} "${manifest}")
  set(out ${CMAKE_CURRENT_BINARY_DIR}/embedded_shaders.cpp)
  add_custom_command(
    OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -DMANIFEST=${list_file} -DOUT=${out}
            -P ${PROJECT_SOURCE_DIR}/cmake/embed_spirv.cmake
    DEPENDS ${spvs} ${list_file} ${PROJECT_SOURCE_DIR}/cmake/embed_spirv.cmake
    COMMENT "Embedding SPIR-V shaders"
    VERBATIM)
  add_library(casg_shaders STATIC ${out})
  target_include_directories(casg_shaders PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
endfunction()
