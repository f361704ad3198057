# Every kernel variant the runtime can load, by name. Each shaders/<name>.comp is compiled as
# kernel <name>; variants of one source differ only by -D defines and are listed below.
# A shader that does not compile fails the build.
file(GLOB comp_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.comp)
foreach(src ${comp_sources})
  get_filename_component(name ${src} NAME_WE)
  casg_add_shader(NAME ${name} SOURCE ${name}.comp)
endforeach()

# Variants.
casg_add_shader(NAME gemm_ta SOURCE gemm.comp DEFINES TRANS_A)
casg_add_shader(NAME gemm_tb SOURCE gemm.comp DEFINES TRANS_B)

casg_embed_shaders()
